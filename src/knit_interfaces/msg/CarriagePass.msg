# Start or end of one carriage pass (/knit/machine/pass).
uint8 START=0
uint8 END=1
uint8 KIND_KNIT=0           # forms loops (knit / tuck / split, with misses)
uint8 KIND_XFER=1           # transfers only
uint8 KIND_SPLIT=2
uint8 KIND_DROP=3
uint8 KIND_MIXED=4

std_msgs/Header header      # stamp: wall time of the event
uint64 seq                  # machine event counter (see NeedleOp.seq)
uint8 event                 # START or END
uint32 pass_id              # 0, 1, 2 ... in knitting order
uint32 row                  # row this pass belongs to (the row a KNIT pass forms; the next row for others)
uint8 kind                  # KIND_*
int8 direction              # +1 increasing needle number, -1 decreasing
float64 racking             # needles, during the pass
string[] carriers           # carriers the pass uses ([] for transfers)
int32 needle_min            # lowest needle the pass works
int32 needle_max            # highest needle the pass works
bool ok                     # END: the pass completed (false: interrupted by a fault)
uint32 ops_done             # END: needle operations done in the pass
