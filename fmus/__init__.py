"""pythonfmu adapters of the plant and the two controllers (FMI 2.0 Co-Simulation).

The FMUs (DESIGN.md): FlexibleSpaceRobot (the plant), SlowRLC (ILRC / ILRCI), FastLQR (fast LQR +
compensation), one per entry of :data:`flexrobot.contract.BUILTINS`. Built by ``flexrobot build``
(:mod:`flexrobot.cosim.build`); see :mod:`flexrobot.fmus.adapter`.
"""
