# Knit topology: loops on needles and which loop is pulled through which (knit_topology.model).
# Loop i is element i of every loop_* array. Needle and row numbers are dimensionless indices.
uint8 BED_FRONT=0
uint8 BED_BACK=1
uint8 KIND_KNIT=0
uint8 KIND_TUCK=1
uint8 KIND_SPLIT=2

std_msgs/Header header      # stamp: wall time when the pattern was parsed
uint64 generation           # increases by one with every new good topology
string source               # pattern file path, or "<text>" / "<default>"
string format               # "alphabet" or "knitout"
string pattern_text         # the exact text parsed (UTF-8), so consumers and bags can re-parse it
float64 gauge               # needles per inch (1/in); 0 = unknown
int32 min_needle            # lowest needle index used
uint32 needle_count         # width of the needle range used

int32[] loop_row            # row (course) in which the loop was formed, 0 = first knitted
int32[] loop_needle         # needle on which it was formed
uint8[] loop_bed            # BED_FRONT (face stitch) or BED_BACK (reverse stitch)
uint8[] loop_kind           # KIND_*
int32[] loop_yarn           # carrier / yarn id
int32[] loop_yarn_order     # position along the yarn path
int8[] loop_direction       # carriage direction when formed: +1 increasing needle, -1 decreasing
int32[] loop_final_needle   # needle holding the loop when it was knitted through (or at the end)
uint8[] loop_final_bed      # bed holding the loop then

uint32[] through_child      # pull-through pair k: loop through_child[k] was pulled through
uint32[] through_parent     #   loop through_parent[k]

float64[] row_racking       # racking while row r was knitted, in needles (back b faces front b+r)
int8[] row_direction        # carriage direction of row r
int32[] row_yarn            # yarn of row r
uint32[] row_source_line    # 1-based line of row r in the source (0 = generated)

uint32[] transfer_row       # transfer k happened before row transfer_row[k]
uint8[] transfer_from_bed
int32[] transfer_from_needle
uint8[] transfer_to_bed
int32[] transfer_to_needle
uint32[] transfer_loop_count # number of loops moved by transfer k
uint32[] transfer_loops      # concatenated loop ids, transfer_loop_count[k] per transfer

uint32[] unconsumed         # loops never knitted through at the end (live top edge)
