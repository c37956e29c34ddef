# Machine state sample (/knit/machine/state, 10-50 Hz and on every change).
uint8 DISCONNECTED=0
uint8 IDLE=1                # connected, not initialised / nothing to knit
uint8 READY=2               # initialised, waiting for the carriage / a job
uint8 KNITTING=3
uint8 PAUSED=4              # stopped on request or by a recoverable fault; resumable
uint8 ERROR=5               # stopped by a critical or fatal fault
uint8 DONE=6                # the job's last row is knitted
uint8 TEST=7                # firmware hardware test mode

std_msgs/Header header      # stamp: wall time of the sample
uint64 seq                  # seq of the last machine event emitted before this sample (see NeedleOp.seq)
uint8 state                 # one of the constants above
string carriage             # carriage type: "knit", "lace", "garter", "virtual", "" = none detected
float64 carriage_position   # carriage centre along the bed from needle 0's axis, m
float64 carriage_needle     # the same in needles (fractional), needles
int8 direction              # +1 increasing needle number, -1 decreasing, 0 standing
float64 racking             # needles (back b faces front b + racking)
uint32 row                  # rows done so far (= index of the row being knitted)
uint32 pass_id              # current / last carriage pass
string[] active_carriers    # carriers that are in
float64 speed               # current carriage speed, m/s
