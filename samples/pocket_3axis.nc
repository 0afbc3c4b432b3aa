(pmcam sample: a three-axis pocket with arcs; plan with --tool-axis 0.707107,0,0.707107)
G21 G90 G94 G17
T1 M6
S12000 M3
G0 X0.06 Y0 Z2.03
G1 Z2.02 F25
G3 X0.06 Y0 Z2.0 I-0.06 J0 (a helical ramp: one turn down to z 2)
G3 X0.06 Y0 I-0.06 J0 (the full circle at z 2)
G1 X0.1
G3 X0 Y0.1 R0.1
G3 X-0.1 Y0 R0.1
G3 X0 Y-0.1 I0.1 J0
G2 X0.1 Y0 R-0.1 (three quarters back, clockwise, R < 0: the long way)
G91 G1 X0.02
G90 G0 Z2.03
M5
M30
