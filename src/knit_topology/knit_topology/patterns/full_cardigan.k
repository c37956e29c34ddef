;!knitout-2
;;Machine: SWGN2
;;Gauge: 14
;;Carriers: 1 2 3 4 5 6 7 8 9 10
;;Position: Center
; full cardigan, 8 needles (knitout twin of full_cardigan.knit)
inhook 1
knit + f0 1
knit + b1 1
knit + f2 1
knit + b3 1
knit + f4 1
knit + b5 1
knit + f6 1
knit + b7 1
releasehook 1
tuck - b7 1
knit - f6 1
tuck - b5 1
knit - f4 1
tuck - b3 1
knit - f2 1
tuck - b1 1
knit - f0 1
tuck + f0 1
knit + b1 1
tuck + f2 1
knit + b3 1
tuck + f4 1
knit + b5 1
tuck + f6 1
knit + b7 1
tuck - b7 1
knit - f6 1
tuck - b5 1
knit - f4 1
tuck - b3 1
knit - f2 1
tuck - b1 1
knit - f0 1
tuck + f0 1
knit + b1 1
tuck + f2 1
knit + b3 1
tuck + f4 1
knit + b5 1
tuck + f6 1
knit + b7 1
tuck - b7 1
knit - f6 1
tuck - b5 1
knit - f4 1
tuck - b3 1
knit - f2 1
tuck - b1 1
knit - f0 1
tuck + f0 1
knit + b1 1
tuck + f2 1
knit + b3 1
tuck + f4 1
knit + b5 1
tuck + f6 1
knit + b7 1
tuck - b7 1
knit - f6 1
tuck - b5 1
knit - f4 1
tuck - b3 1
knit - f2 1
tuck - b1 1
knit - f0 1
tuck + f0 1
knit + b1 1
tuck + f2 1
knit + b3 1
tuck + f4 1
knit + b5 1
tuck + f6 1
knit + b7 1
outhook 1
