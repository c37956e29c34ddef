# The machine asks for the next row (AYAB reqLine; /knit/machine/row_request).
std_msgs/Header header      # stamp: wall time of the request
uint32 line                 # line number the firmware asks for (AYAB: modulo 256)
uint32 row                  # the same as an absolute row index (unwrapped)
uint8 error                 # firmware error code (0 = success)
