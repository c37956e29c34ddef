# The back bed was racked (/knit/machine/racking).
std_msgs/Header header      # stamp: wall time of the change
uint64 seq                  # machine event counter (see NeedleOp.seq)
float64 from_rack           # needles
float64 to_rack             # needles (back b faces front b + to_rack)
uint32 before_pass          # the next pass, which runs at to_rack
