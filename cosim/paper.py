"""The paper's closed loop as components and connections (no plant code imported here)."""

#: The paper's closed loop: plant -> slow, plant -> fast, slow -> fast, slow -> plant (tau_0),
#: fast -> plant (tau_m), all by name.
PAPER_WIRING = (("plant", "slow"), ("plant", "fast"), ("slow", "fast"), ("slow", "plant"), ("fast", "plant"))


#: instance name -> model identifier of the paper's closed loop
PAPER_COMPONENTS = {"plant": "FlexibleSpaceRobot", "slow": "SlowRLC", "fast": "FastLQR"}
