# A Brother KH-9xx domestic single-bed machine (200 needles, no ribber): no back bed, no racking, no sliders.
name: brother_single_bed
description: Brother KH-9xx-like single bed (200 needles), no ribber
aliases: [Brother, KH-910, KH-930, KH-940, KH-965, KH-970]
gauge: 5.6
beds: 1
needles: 200
max_rack: 0
rack_fractions: [0.0]
carriers: null
sliders: false
loops_per_needle: 4
