# A row (course) is finished (/knit/machine/row_done): the twin grows the fabric by it.
std_msgs/Header header      # stamp: wall time the row was finished
uint64 seq                  # machine event counter (see NeedleOp.seq); every event of the row has a smaller seq
uint32 row                  # index of the finished row, 0 = first
uint32[] pass_ids           # passes of the row (transfer passes before it and its knitting pass)
uint32 loops                # loops formed in the row
bool last_row               # the job's last row
