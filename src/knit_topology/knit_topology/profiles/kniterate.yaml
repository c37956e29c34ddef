# Kniterate: 252 needles, carriers "1".."6" and whole or half-pitch racking (x.5) as its knitout backend
# (textiles-lab/knitout-backend-kniterate) requires; that backend turns x.25 into x.5, so x.25 is accepted too.
# No sliders. max_rack 8 is a setting, not a figure from the maker: check your machine.
name: kniterate
description: Kniterate 7-gauge V-bed, no sliders
aliases: [Kniterate]
gauge: 7
beds: 2
needles: 252
max_rack: 8
rack_fractions: [0.0, 0.25, 0.5]
carriers: ["1", "2", "3", "4", "5", "6"]
sliders: false
loops_per_needle: 4
