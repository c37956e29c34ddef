# The limits the twin had before machine profiles: a generic two-bed V-bed.
name: legacy
description: generic V-bed (the twin's original limits), no sliders
aliases: [generic]
beds: 2                  # 2 = V-bed (front and back), 1 = single bed
needles: 200             # needles per bed
max_rack: 4              # |racking| in needles
rack_fractions: null     # allowed fractional parts of a racking (racking - floor(racking)); null = any
carriers: null           # carrier names the machine has; null = any names, any number
sliders: false           # slider needles (fs/bs) that hold loops during transfers
loops_per_needle: 0      # warn when a needle holds more loops than this; 0 = never
