# A Shima Seiki SWG-class WholeGarment V-bed, the machine knitout's examples are written for.
# needles, carriers and loops_per_needle follow the SWG091N2 defaults of the virtual-knitting-machine package;
# quarter-pitch racking (x.25) as the knitout documentation describes for the SWGN2. max_rack 8 is a setting
# within the 6-12 needles knit.work gives as common: check your machine and edit (or copy) this file.
name: swg_vbed
description: Shima Seiki SWG-like WholeGarment V-bed with sliders (15 gauge)
aliases: [SWG091N2, SWG041N2, SWGN2, SWGXYZ, SWG, Shima]
gauge: 15
beds: 2
needles: 540
max_rack: 8
rack_fractions: [0.0, 0.25]
carriers: ["1", "2", "3", "4", "5", "6", "7", "8", "9", "10"]
sliders: true
loops_per_needle: 4
