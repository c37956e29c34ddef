# A yarn carrier was brought in or taken out (/knit/machine/carriers), knitout in/out/inhook/releasehook/outhook.
uint8 IN=0
uint8 OUT=1
uint8 INHOOK=2
uint8 RELEASEHOOK=3
uint8 OUTHOOK=4

std_msgs/Header header      # stamp: wall time of the event
uint64 seq                  # machine event counter (see NeedleOp.seq)
uint8 event                 # IN, OUT, INHOOK, RELEASEHOOK or OUTHOOK
string[] carriers           # carrier set
uint32 before_pass          # the next pass
