%
(facing pass with stepped feeds under a rising cutting load, then a rapid return)
N10 G21 G91                          (incremental, mm)
N20 G1 Z5 F200 (LOAD Z=1000)
N30 Z5 F400 (LOAD Z=2000)
N40 Z5 F600 (LOAD Z=3000)
N50 Z5 F800 (LOAD Z=4000)
N60 G0 Z-20 (LOAD Z=0)               (rapid back to program zero)
N70 M2
%
