"""pythonfmu adapters of the plant and the two controllers (FMI 2.0 Co-Simulation).

The FMUs (DESIGN.md): FlexibleSpaceRobot (the plant), SlowRLC (ILRC / ILRCI), FastLQR (fast LQR +
compensation). Built by ``flexrobot build``; see :mod:`flexrobot.fmus.adapter`.
"""

#: model identifier -> (module, class) of the unit it adapts
FMU_UNITS = {
    "FlexibleSpaceRobot": ("flexrobot.plant.plantunit", "PlantUnit",
                           "Fully flexible free-floating space robot (Fu & Chen 2020), 10 DOF"),
    "SlowRLC": ("flexrobot.controllers.units", "SlowUnit",
                "Slow-subsystem input-limited repetitive learning controller ILRC / ILRCI"),
    "FastLQR": ("flexrobot.controllers.units", "FastUnit",
                "Fast-subsystem LQR and joint flexibility compensation"),
}
