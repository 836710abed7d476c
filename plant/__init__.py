"""The fully flexible free-floating space robot of Fu & Chen (2020), sections 1-2.

Plain numpy/numba physics, no FMI code. The model function, in the paper's coordinates::

    dx = state_derivative(t, x, u, params=None)

with x = [q_b, q_0, q_1, q_2, delta_11, delta_12, delta_21, delta_22, q_m1, q_m2] and their
velocities (20), u = [tau_0, tau_m1, tau_m2]; params defaults to the paper's values.
"""

from .decomposition import (SlowModel, fast_model, linearized_system, natural_frequencies,
                            slow_manifold, slow_model)
from .integrate import METHODS, IntegrationError, Integrator, simulate
from .model import (COORDINATES, INITIAL_STATE, INPUT_NAMES, STATE_NAMES, VELOCITIES,
                    angular_momentum, base_position, coriolis_matrix, coriolis_vector,
                    end_effector_position, joint_positions, joint_torque, kinetic_energy,
                    link_deflection, mass_matrix, potential_energy, rest_state, state_derivative,
                    total_energy)
from .params import DEFAULT_PARAMS, PARAMETER_INFO, PlantParams

__all__ = [
    "COORDINATES", "DEFAULT_PARAMS", "INITIAL_STATE", "INPUT_NAMES", "METHODS", "PARAMETER_INFO",
    "STATE_NAMES", "VELOCITIES", "IntegrationError", "Integrator", "PlantParams", "SlowModel",
    "angular_momentum", "base_position", "coriolis_matrix", "coriolis_vector",
    "end_effector_position", "fast_model", "joint_positions", "joint_torque", "kinetic_energy",
    "link_deflection", "linearized_system", "mass_matrix", "natural_frequencies",
    "potential_energy", "rest_state", "simulate", "slow_manifold", "slow_model", "state_derivative",
    "total_energy",
]
