;!knitout-2
;;Machine: SWGN2
;;Gauge: 14
;;Carriers: 1 2 3 4 5 6 7 8 9 10
;;Position: Center
; 1x1 rib, 8 needles x 8 rows (knitout twin of rib1x1.knit)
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
knit - b7 1
knit - f6 1
knit - b5 1
knit - f4 1
knit - b3 1
knit - f2 1
knit - b1 1
knit - f0 1
knit + f0 1
knit + b1 1
knit + f2 1
knit + b3 1
knit + f4 1
knit + b5 1
knit + f6 1
knit + b7 1
knit - b7 1
knit - f6 1
knit - b5 1
knit - f4 1
knit - b3 1
knit - f2 1
knit - b1 1
knit - f0 1
knit + f0 1
knit + b1 1
knit + f2 1
knit + b3 1
knit + f4 1
knit + b5 1
knit + f6 1
knit + b7 1
knit - b7 1
knit - f6 1
knit - b5 1
knit - f4 1
knit - b3 1
knit - f2 1
knit - b1 1
knit - f0 1
knit + f0 1
knit + b1 1
knit + f2 1
knit + b3 1
knit + f4 1
knit + b5 1
knit + f6 1
knit + b7 1
knit - b7 1
knit - f6 1
knit - b5 1
knit - f4 1
knit - b3 1
knit - f2 1
knit - b1 1
knit - f0 1
outhook 1
