%
(dwell with a shaker load: 1 s of a 60 N sine at 200 Hz on the resting axis)
N10 G21 G90
N20 G0 Z5
N30 G4 P1.0 (LOAD AZ=60 FREQ=200)
N40 G4 P0.2 (LOAD AZ=0 FREQ=0)
N50 M30
%
