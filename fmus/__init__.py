"""The pythonfmu adapter: one FMI 2.0 Co-Simulation slave over any registered unit
(:mod:`flexrobot.fmus.adapter`), and the reference of the FMUs' variables generated from the units'
declarations (:mod:`flexrobot.fmus.reference`, docs/fmus.md). ``flexrobot build``
(:mod:`flexrobot.cosim.build`) makes one FMU per unit registered in :func:`flexrobot.contract.units`:
FlexibleSpaceRobot (the plant), SlowRLC (ILRC / ILRCI) and FastLQR (fast LQR + compensation).
"""
