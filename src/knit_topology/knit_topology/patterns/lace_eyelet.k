;!knitout-2
;;Machine: SWGN2
;;Gauge: 14
;;Carriers: 1 2 3 4 5 6 7 8 9 10
;;Position: Center
; lace eyelet on jersey, 7 needles x 6 rows (knitout twin of lace_eyelet.knit)
inhook 1
knit + f0 1
knit + f1 1
knit + f2 1
knit + f3 1
knit + f4 1
knit + f5 1
knit + f6 1
releasehook 1
knit - f6 1
knit - f5 1
knit - f4 1
knit - f3 1
knit - f2 1
knit - f1 1
knit - f0 1
knit + f0 1
knit + f1 1
knit + f2 1
knit + f3 1
knit + f4 1
knit + f5 1
knit + f6 1
xfer f3 b3
rack -1
xfer b3 f2
rack 0
knit - f6 1
knit - f5 1
knit - f4 1
knit - f3 1
knit - f2 1
knit - f1 1
knit - f0 1
knit + f0 1
knit + f1 1
knit + f2 1
knit + f3 1
knit + f4 1
knit + f5 1
knit + f6 1
knit - f6 1
knit - f5 1
knit - f4 1
knit - f3 1
knit - f2 1
knit - f1 1
knit - f0 1
outhook 1
