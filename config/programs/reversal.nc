%
(reversal test: back and forth over 2 mm at 600 mm/min under a 3000 N load, G90)
N10 G21 G90 (LOAD Z=3000)
N20 G1 Z2 F600
N30 Z0
N40 Z2
N50 Z0
N60 G4 P0.2
N70 M30
%
