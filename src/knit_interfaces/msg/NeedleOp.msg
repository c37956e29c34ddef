# One needle operation as done by the machine (/knit/machine/needle_ops), in knitout's vocabulary.
uint8 KNIT=0
uint8 TUCK=1
uint8 MISS=2
uint8 SPLIT=3
uint8 XFER=4
uint8 DROP=5
uint8 BED_FRONT=0           # knitout f
uint8 BED_BACK=1            # knitout b

std_msgs/Header header      # stamp: wall time the carriage worked the needle
uint64 seq                  # machine event counter over every event topic (ops, passes, racking, carriers,
                            # rows, faults): consumers apply events in seq order, whatever topic they came on
uint8 op                    # KNIT, TUCK, MISS, SPLIT, XFER or DROP
uint8 bed                   # BED_FRONT or BED_BACK
int32 needle                # needle number
uint8 target_bed            # SPLIT / XFER: bed receiving the loops
int32 target_needle         # SPLIT / XFER: needle receiving the loops
string[] carriers           # carrier set ([] for XFER / DROP)
int8 direction              # +1 increasing needle number, -1 decreasing, 0 none (XFER / DROP)
uint32 pass_id              # CarriagePass.pass_id
uint32 row                  # row (course) being formed
uint32 source_line          # 1-based line of the op in the program (0 = generated)
