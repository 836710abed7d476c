"""The fully flexible free-floating space robot of Fu & Chen (2020), sections 1-2.

Plain numpy/numba physics, no FMI code. The model function, in the paper's coordinates::

    dx = state_derivative(t, x, u, params=None)

with x = [q_b, q_0, q_1, q_2, delta_11, delta_12, delta_21, delta_22, q_m1, q_m2] and their
velocities (20), u = [tau_0, tau_m1, tau_m2]; params defaults to the paper's values.

The names below are imported on first use, so that ``flexrobot.plant.params`` and
``flexrobot.plant.declaration`` (plain numpy) load without compiling the numba kernels.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "decomposition": ("SlowModel", "fast_model", "linearized_system", "natural_frequencies",
                      "slow_manifold", "slow_model"),
    "integrate": ("IntegrationError", "Integrator", "simulate"),
    "declaration": ("COORDINATES", "INITIAL_STATE", "INPUT_NAMES", "METHODS", "STATE_NAMES",
                    "VELOCITIES"),
    "model": ("angular_momentum", "base_position", "coriolis_matrix", "coriolis_vector",
              "end_effector_position", "joint_positions", "joint_torque", "kinetic_energy",
              "link_deflection", "mass_matrix", "potential_energy", "rest_state",
              "state_derivative", "total_energy"),
    "params": ("DEFAULT_PARAMS", "PARAMETER_INFO", "PlantParams"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS)
