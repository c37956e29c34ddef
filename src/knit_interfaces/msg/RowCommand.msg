# The host's answer to a RowRequest (AYAB cnfLine; /knit/machine/row_command): which needles are selected.
std_msgs/Header header      # stamp: wall time the line was sent
uint32 line                 # line number answered (AYAB: modulo 256)
uint32 row                  # absolute row index
uint32 pattern_row          # row of the pattern that was sent (differs from row after SetNextRow)
int32 first_needle          # needle of selection[0]
uint8[] selection           # 1 = needle selected, 0 = not, one per needle from first_needle
bool last_line              # the job ends with this line
