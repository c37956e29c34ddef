# What machine the twin follows (latched on /knit/machine/info). Knitout vocabulary: beds f/b, racking in needles.
std_msgs/Header header      # stamp: wall time when the machine was identified
string model                # e.g. "virtual", "KH910", "KH930", "KH270"
string firmware             # firmware / API version text ("" = unknown)
uint8 api_version           # AYAB API version (0 = not an AYAB device)
float64 gauge               # needles per inch (1/in)
float64 needle_pitch        # needle spacing, m
uint32 needles_per_bed      # needles on each bed
int32 min_needle            # number of the leftmost needle
uint8 beds                  # 1 (single bed, e.g. Brother KH-9xx) or 2 (V-bed)
uint8 sliders               # slider beds (0 = none)
string[] carriers           # carrier names, front to back (knitout ;;Carriers:)
float64 max_rack            # largest |racking|, needles
float64 rack_step           # smallest racking increment, needles (e.g. 1, 0.25)
float64 carriage_speed      # nominal carriage speed, m/s
float64 row_time            # nominal time per row (pass turnaround included), s
