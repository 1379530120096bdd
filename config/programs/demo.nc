%
(ballscrew_ros demo: a rapid, the paper's feeds under a 5000 N axial load, then dwells with)
(a 30 N and a 60 N shaker sine at 170, 200 and 230 Hz, the paper's harmonic test)
(program zero = the nut's start position; travel in mm)
N10 G21 G90
N20 G0 Z20                          (rapid to the cut)
N30 G1 Z21.667 F200 (LOAD Z=5000)   (0.5 s at each feed)
N40 G1 Z25 F400
N50 G1 Z30 F600
N60 G1 Z36.667 F800
N70 G4 P0.3 (LOAD Z=0 AZ=30 FREQ=170)
N80 G4 P0.3 (LOAD AZ=30 FREQ=200)
N90 G4 P0.3 (LOAD AZ=30 FREQ=230)
N100 G4 P0.3 (LOAD AZ=60 FREQ=170)
N110 G4 P0.3 (LOAD AZ=60 FREQ=200)
N120 G4 P0.3 (LOAD AZ=60 FREQ=230)
N130 M30
%
