"""The robot moving: an animation of a run, drawn from its recorded states (``flexrobot animate``).

Every frame shows, in the inertial frame with the system centre of mass at the origin (eq. 3):

* the base B0: a square of side a = sqrt(6 J_0 / m_0), the uniform plate with the base's mass and
  inertia, centred at r_0 and turned with the base; its spring, a zigzag from r_0 to the joint
  O_1, of length l_0 + q_b (drawn to scale, its value printed);
* the links B1, B2 as their deflected shapes (eq. 1), the deflection magnified by K::

      p_i(s) = O_i + s e_i + K v_i(s) e_i',   v_i(s) = sum_j sin(j pi s / l_i) delta_ij,  0 <= s <= l_i

  with the chord O_i -> O_i+1 (the undeformed link) drawn thin beside it;
* the joints O_1, O_2, each with a tick at its motor's rotor angle: the link's chord turned by
  K_sigma sigma_i (sigma_i = q_mi - q_i), so the tick lies on the link when the joint is rigid;
* the end-effector path so far and the tip; the target, where qd_0..2 are recorded: the rigid
  robot at q_d (no deformation), faint; the time and q_b, sigma_1, sigma_2.

The positions r_0, O_1, O_2 and the tip are the plant's own kinematics
(:func:`flexrobot.plant.base_position`, :func:`~flexrobot.plant.joint_positions`,
:func:`~flexrobot.plant.end_effector_position`) and v_i is :func:`~flexrobot.plant.link_deflection`;
the unit vectors are the chords of those positions (e_0 along r_0 -> O_1, e_i along O_i -> O_i+1,
e_i' = e_i turned by +90 degrees), so no kinematics is derived twice.

Frames are at t_0 + k speed / fps (k = 0, 1, ... up to the last recorded time): ``speed``
simulated seconds per second of animation. Each frame's state is linearly interpolated between
the two recorded samples around its time. The plant's parameters are given: those the run used
(:func:`flexrobot.robot.animation.run_parameters` finds them for a results folder).

GIF through pillow (no external program); MP4 through the optional package ``imageio-ffmpeg``.
Drawing is headless: one matplotlib Figure on an Agg canvas whose artists are updated per frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..contract import ResultsError, UsageError
from ..plant.declaration import COORDINATES
from ..plant.params import DEFAULT_PARAMS, PlantParams

__all__ = ["Animation", "RobotShape", "check_options", "default_scales", "frame_times", "robot_shape",
           "write_animation"]

#: points along each link where its deflected shape is evaluated
SPAN_POINTS = 41
#: the largest drawn link deflection, as a fraction of the shorter link, of the default K
DEFLECTION_FRACTION = 0.05
#: the largest drawn joint deformation (rad) of the default K_sigma (15 degrees)
JOINT_ANGLE = math.radians(15.0)
#: default frame size (pixels) and resolution
SIZE, DPI = (640, 480), 100
FORMATS = (".gif", ".mp4")
#: GIF frames shorter than 2/100 s are shown at 1/10 s by browsers
MAX_GIF_FPS = 50
_TARGETS = ("qd_0", "qd_1", "qd_2")


@dataclass(frozen=True)
class RobotShape:
    """What one frame draws of the robot, in metres, inertial frame (centre of mass at the origin)."""

    base: np.ndarray          #: r_0 (2,), the base's centre of mass
    base_outline: np.ndarray  #: (5, 2) the base square, closed
    joints: np.ndarray        #: (2, 2) [O_1, O_2]
    links: tuple              #: (p_1 (n, 2), p_2 (n, 2)): the deflected links, s = 0 .. l_i
    tip: np.ndarray           #: (2,) the end effector, p_2(l_2)
    rotors: np.ndarray        #: (2, 2) unit vectors of the rotor ticks at O_1, O_2


@dataclass(frozen=True)
class Animation:
    """What :func:`write_animation` wrote, and how."""

    path: Path
    frames: int
    fps: float
    speed: float
    scale: float        #: K, the link deflection's magnification
    joint_scale: float  #: K_sigma, the joint deformation's magnification
    parameters: str     #: where the plant parameters came from

    def record(self) -> dict:
        """The summary.json entry: file name, frames, fps, speed, K, K_sigma, parameters."""
        return {"file": self.path.name, "frames": self.frames, "fps": self.fps, "speed": self.speed,
                "scale": self.scale, "joint_scale": self.joint_scale, "parameters": self.parameters}

    def describe(self) -> str:
        return (f"{self.frames} frames at {self.fps:g} fps, {self.speed:g} s per second; link "
                f"deflection x{self.scale:g}, joint deformation x{self.joint_scale:g}; plant "
                f"parameters from {self.parameters}")


def _perp(u: np.ndarray) -> np.ndarray:
    return np.array([-u[1], u[0]])


def _unit(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    return d / np.hypot(*d)


def _turn(u: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])


def base_side(params: PlantParams) -> float:
    """a = sqrt(6 J_0 / m_0) (m): the uniform square plate of the base's mass and inertia."""
    return math.sqrt(6.0 * params.J_0 / params.m_0)


def robot_shape(x, params: PlantParams = DEFAULT_PARAMS, scale: float = 1.0,
                joint_scale: float = 1.0, n: int = SPAN_POINTS) -> RobotShape:
    """The drawn robot at state x (10 coordinates, or the 20 of the state): the plant's positions
    of base, joints and tip, the links p_i(s) = O_i + s e_i + scale v_i(s) e_i' at n points, and
    the rotor ticks e_i turned by joint_scale sigma_i (module docstring)."""
    from ..plant import base_position, end_effector_position, joint_positions, link_deflection

    x = np.asarray(x, dtype=float)
    r0 = base_position(x, params)
    joints = joint_positions(x, params)
    tip = end_effector_position(x, params)
    ends = (joints[1], tip)
    links, rotors = [], []
    for i, (length, end) in enumerate(zip((params.l_1, params.l_2), ends)):
        e = _unit(joints[i], end)
        s = np.linspace(0.0, length, n)
        v = scale * link_deflection(x, i + 1, s, params)
        links.append(joints[i] + np.outer(s, e) + np.outer(v, _perp(e)))
        rotors.append(_turn(e, joint_scale * (x[8 + i] - x[2 + i])))
    e0 = _unit(r0, joints[0])
    half = 0.5 * base_side(params)
    corners = [(1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1)]
    outline = np.array([r0 + half * (a * e0 + b * _perp(e0)) for a, b in corners])
    return RobotShape(r0, outline, joints, tuple(links), tip, np.array(rotors))


def frame_times(t0: float, t1: float, fps: float, speed: float) -> np.ndarray:
    """t_0 + k speed / fps for k = 0, 1, ... while the time is within [t0, t1] (s)."""
    dt = speed / fps
    count = int(math.floor((t1 - t0) / dt * (1 + 1e-12) + 1e-9)) + 1
    return t0 + dt * np.arange(max(count, 1))


def _nice_floor(value: float) -> float:
    """The largest of 1, 2, 5 x 10^n not above value, at least 1 (a drawing is never shrunk)."""
    if not (math.isfinite(value) and value > 1.0):
        return 1.0
    exp = math.floor(math.log10(value))
    return max(m * 10.0 ** exp for m in (1, 2, 5) if m * 10.0 ** exp <= value)


def default_scales(states: np.ndarray, params: PlantParams) -> tuple[float, float]:
    """(K, K_sigma) for states (m, 10+): the largest link deflection over the states drawn as
    about DEFLECTION_FRACTION of the shorter link, the largest |sigma| as about JOINT_ANGLE;
    rounded down to 1, 2 or 5 x 10^n, never below 1."""
    from ..plant import link_deflection

    peak = 0.0
    for i, length in ((1, params.l_1), (2, params.l_2)):
        s = np.linspace(0.0, length, SPAN_POINTS)
        for x in states:
            peak = max(peak, float(np.nanmax(np.abs(link_deflection(x, i, s, params)), initial=0.0)))
    sigma = np.nanmax(np.abs(states[:, 8:10] - states[:, 2:4]), initial=0.0)
    k = _nice_floor(DEFLECTION_FRACTION * min(params.l_1, params.l_2) / peak) if peak > 0 else 1.0
    k_sigma = _nice_floor(JOINT_ANGLE / sigma) if sigma > 0 else 1.0
    return k, k_sigma


def _instance_with(columns: dict, names, preferred: str | None) -> tuple[str | None, list[str]]:
    """The instance whose columns hold the most of ``names`` (``preferred`` first on a tie) and
    the names it lacks."""
    instances = [preferred] if preferred else []
    instances += [c.split(".", 1)[0] for c in columns if "." in c]
    best, missing = None, list(names)
    for inst in dict.fromkeys(instances):
        lack = [n for n in names if f"{inst}.{n}" not in columns]
        if len(lack) < len(missing):
            best, missing = inst, lack
    return best, missing


def _states(columns: dict, times, at, instance: str | None, where: str) -> np.ndarray:
    """The 10 coordinates at times ``at`` (m, 10), linearly interpolated; ResultsError naming
    the variables the results lack."""
    inst, missing = _instance_with(columns, COORDINATES, instance)
    if missing:
        names = ", ".join(f"{inst}.{n}" if inst else n for n in missing)
        raise ResultsError(f"{where}: the animation needs the plant's coordinates; the results lack {names}")
    return np.column_stack([np.interp(at, times, columns[f"{inst}.{n}"]) for n in COORDINATES])


def _targets(columns: dict, times, at) -> np.ndarray | None:
    """q_d at times ``at`` (m, 3) from the first instance recording qd_0..2, or None."""
    inst, missing = _instance_with(columns, _TARGETS, None)
    if missing:
        return None
    return np.column_stack([np.interp(at, times, columns[f"{inst}.{n}"]) for n in _TARGETS])


def check_options(path: Path, fps, speed, scale, joint_scale) -> None:
    if path.suffix.lower() not in FORMATS:
        raise UsageError(f"--out {path}: the animation is written as .gif or .mp4")
    for name, value in (("--fps", fps), ("--speed", speed), ("--scale", scale),
                        ("--joint-scale", joint_scale)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UsageError(f"{name} {value!r}: must be a finite positive number")
    if path.suffix.lower() == ".gif" and fps > MAX_GIF_FPS:
        raise UsageError(f"--fps {fps:g}: a GIF shows at most {MAX_GIF_FPS} frames per second "
                         "(viewers slow down shorter frames); write .mp4 for more")


def write_animation(path, times, columns: dict, params: PlantParams = DEFAULT_PARAMS, *,
                    title: str = "", instance: str | None = None, scale: float | None = None,
                    joint_scale: float | None = None, fps: float = 20.0, speed: float = 1.0,
                    size: tuple[int, int] = SIZE, parameters: str | None = None,
                    source: str = "results") -> Animation:
    """Write the animation of recorded columns ("<instance>.<variable>" -> (n,) at ``times``) to
    ``path`` (.gif or .mp4); return what was written. ``instance``: the plant's instance name
    (default: the one whose columns hold the coordinates). ``scale``/``joint_scale``: K and
    K_sigma (default :func:`default_scales`). ``parameters``: where ``params`` came from, for
    the record; ``source``: names the results in messages. UsageError for a bad option,
    ResultsError where coordinates are missing."""
    path = Path(path)
    check_options(path, fps, speed, scale, joint_scale)
    times = np.asarray(times, dtype=float)
    at = frame_times(float(times[0]), float(times[-1]), fps, speed)
    states = _states(columns, times, at, instance, source)
    auto = (None, None)
    if scale is None or joint_scale is None:  # from every recorded sample: the same for any fps
        auto = default_scales(_states(columns, times, times, instance, source), params)
    k = scale if scale is not None else auto[0]
    k_sigma = joint_scale if joint_scale is not None else auto[1]
    shapes = [robot_shape(x, params, k, k_sigma) for x in states]
    qd = _targets(columns, times, at)
    from ..plant import rest_state

    goals = None if qd is None else [robot_shape(rest_state(q), params) for q in qd]
    from .draw import render_frames

    images = render_frames(shapes, goals, at, states, params, k, k_sigma, title, size)
    if path.suffix.lower() == ".gif":
        _write_gif(path, images, fps, len(at))
    else:
        _write_mp4(path, images, fps, size)
    origin = parameters or ("the paper's defaults" if params == DEFAULT_PARAMS else "the caller")
    return Animation(path, len(at), float(fps), float(speed), k, k_sigma, origin)


def gif_durations(n: int, fps: float) -> list[int]:
    """Frame durations (ms) of n frames at fps: GIF counts in hundredths of a second, so frame k
    lasts round(100 (k+1) / fps) - round(100 k / fps) of them, which keeps frame k at k / fps
    to within 5 ms (12, 13, 13, 12 cs at 8 fps)."""
    edges = np.round(100.0 * np.arange(n + 1) / fps).astype(int)
    return (10 * np.diff(edges)).tolist()


def _write_gif(path: Path, images, fps: float, n: int) -> None:
    """An endless GIF of n frames; each mapped onto the first frame's palette (no flicker, fast)
    and handed to pillow as it is drawn, so that only pillow's own copy of the frames is held."""
    from PIL import Image

    images = iter(images)
    first = Image.fromarray(next(images)).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    rest = (Image.fromarray(rgb).quantize(palette=first, dither=Image.Dither.NONE) for rgb in images)
    path.parent.mkdir(parents=True, exist_ok=True)
    first.save(path, save_all=True, append_images=rest, duration=gif_durations(n, fps), loop=0)


def _write_mp4(path: Path, images, fps: float, size) -> None:
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise UsageError(f"--out {path}: MP4 needs the package imageio-ffmpeg "
                         "(pip install imageio-ffmpeg); GIF needs nothing more") from exc
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = imageio_ffmpeg.write_frames(str(path), size, fps=fps, macro_block_size=1)
    writer.send(None)
    try:
        for rgb in images:
            writer.send(np.ascontiguousarray(rgb))
    finally:
        writer.close()
