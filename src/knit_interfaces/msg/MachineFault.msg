# A machine fault (/knit/machine/fault; also on /knit/status and /diagnostics).
uint8 WARNING=0             # knitting goes on
uint8 RECOVERABLE=1         # machine paused; resume continues where it stopped
uint8 CRITICAL=2            # machine stopped; the job cannot go on as programmed
uint8 FATAL=3               # machine unusable until reset

std_msgs/Header header      # stamp: wall time of the fault
uint64 seq                  # machine event counter (see NeedleOp.seq)
uint8 severity              # WARNING, RECOVERABLE, CRITICAL or FATAL
string code                 # DROPPED_LOOP, RACK_OUT_OF_RANGE, CARRIER_JAM, CHECKSUM, WRONG_STATE, NO_CARRIAGE,
                            # ROW_MISMATCH, KNIT_ON_EMPTY, TOO_MANY_LOOPS, LONG_FLOAT, HOOK_BLOCKED, OVERSTRETCH,
                            # PROTOCOL, DEVICE
string message              # human-readable, names what and where
int32 row                   # row being knitted (-1 = none)
int32 pass_id               # pass (-1 = none)
uint8 bed                   # NeedleOp.BED_* of the needle
int32 needle                # needle concerned (meaningful when has_needle)
bool has_needle             # the fault is at one needle
