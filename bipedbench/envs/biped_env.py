"""Gymnasium environments: one env class for every robot × backend.

Ids: ``bipedbench/<Robot>-<backend>-<version>`` (e.g. ``bipedbench/Walker2d-mujoco-v2``),
registered on ``import bipedbench`` (``bipedbench.env_ids``), one per robot × backend ×
released version. An id
never changes behaviour in place: any change of observation, reward, dynamics or
termination gets a new version, and the old one stays registered.
"""

from __future__ import annotations

import collections
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from bipedbench.backends import make_backend
from bipedbench.env_ids import env_id, register_envs, registered_env_ids
from bipedbench.envs.perturbations import Perturbation
from bipedbench.envs.task import ACTION_DIM, OBS_CLIP, OBS_DIM, WalkTask
from bipedbench.interface import BipedState, Snapshot
from bipedbench.rewards.default import DEFAULT_TERMS
from bipedbench.robots.description import torque_limit
from bipedbench.robots.registry import ROBOTS

_REWARD_KEYS = tuple(f"reward_{t}" for t in DEFAULT_TERMS)


@dataclass(frozen=True)
class EnvSnapshot:
    """An exact copy of the env's state: the simulator's and the task's."""

    robot: str
    backend: Snapshot
    z0: float
    potential: float
    observed_contacts: np.ndarray
    last_obs: np.ndarray


class BipedEnv(gym.Env[np.ndarray, np.ndarray]):
    """A planar biped walking forward, on any backend (Roboschool's locomotion task).

    ## Robots
    Each robot's figures, versions and the decisions behind them are documented with the
    robot (its module docstring), not here:
    - ``walker2d``: Roboschool's Walker2d (``Walker2DBulletEnv-v0``), torque control,
      control step 0.0165 s = 4 physics steps. v2 (the latest) and v1 are Roboschool's
      walker as pybullet_envs simulates it; v0 is bipedbench's first model of it
      (``bipedbench/robots/walker2d.py``).
    - ``atlas``: a boom-constrained (sagittal-plane) Atlas, position targets, control step
      4 ms = 4 physics steps. **v2 (the latest) is the paper's robot**: the authors' Webots
      Atlas, 65.95 kg without arms, with Webots' placeholder inertias, its changed foot, no
      hard stops, Webots' soft contact, servos and the authors' observation
      (``bipedbench/robots/atlas_v2.py``). v1 gives those servos and the authors' task to
      Roboschool's 182 kg Atlas v4; v0 drives that Atlas with stiff PD control
      (``bipedbench/robots/atlas.py``). Kept for comparison and for their committed runs.

    ## Env kwargs
    - ``joint_ranges`` (Walker2d v1): ``"paper"`` (default) — hip −25°…115°, knee
      0°…150°, ankle ±45°, flexion / dorsiflexion positive in the action and the
      observation; ``"roboschool"`` — walker2d.xml's stock ranges, hip −150°…0°, knee
      0°…150° of flexion, ankle ±45°, with walker2d.xml's knee sign in the action and the
      observation (its knee turns about −y: +1 extends the knee, and ``obs[10]``,
      ``obs[11]``, ``obs[16]``, ``obs[17]`` are negated), so that policies and numbers
      carry over from pybullet_envs.

    ``perturbation`` (every id): a :class:`bipedbench.envs.perturbations.Perturbation` or a dict
    of its fields — mass, torso mass, friction, motor strength and joint damping scales, a
    floor slope (gravity tilted), pushes on the torso at given steps, observation and action
    noise, action latency; see that module. The default changes nothing.

    ``reward`` (every id): a training reward spec (``"paper"``, ``"paper_rd"``, …) applied by
    :class:`bipedbench.envs.wrappers.GaitReward`; ``info`` keeps r^d's terms.

    ``render_mode="rgb_array"`` (every id): ``render()`` returns a 640 × 480 side view that
    tracks the robot, one frame per control step (``metadata["render_fps"]``). MuJoCo draws
    it with its own renderer, headless through EGL: without a display, importing the MuJoCo
    backend sets ``MUJOCO_GL=egl`` (``disable`` where there is no EGL library) unless
    ``MUJOCO_GL`` is already set, which it never changes. PyBullet uses its software
    renderer (TinyRenderer). Rendering changes nothing in the dynamics.

    ``info["joint_angles"]`` and every ``BipedState`` keep the flexion-positive convention.
    ``reset(options={"joint_angles": q})`` starts from the angles ``q`` (6, rad, that
    convention) instead of the random draw; any other option is an error.

    ## Action space
    ``Box(-1, 1, (6,), float32)`` for the joints ``rh, rk, ra, lh, lk, la`` (right/left
    hip, knee, ankle). Torque robots apply ``clip(a, -1, 1) · max_torque`` (Walker2d:
    40, 40, 12 N m). Out-of-range actions are clipped, as in Roboschool; an action of the
    wrong shape or with NaN/inf raises ``ValueError``.

    ## Observation space
    ``Box(-5, 5, (22,), float32)``, every entry clipped to ±5:

    | idx | observation |
    |---|---|
    | 0 | torso height minus its height at reset (m) |
    | 1, 2 | sin, cos of the angle to the target (1 km ahead along +x) in the torso's yaw frame |
    | 3, 4, 5 | 0.3 · torso velocity (forward, lateral, vertical) in the torso's yaw frame |
    | 6, 7 | torso roll, pitch (rad; pitch > 0 leans forward) |
    | 8 … 19 | per joint (rh, rk, ra, lh, lk, la): angle normalised to [−1, 1], 0.1 · q̇ |
    | 20, 21 | right, left foot touches the floor (0/1), at the current step |

    Joint angles use the paper's convention: flexion / dorsiflexion positive.

    Atlas-v2 fills the same 22 entries the way the authors' Webots env does
    (``WalkTaskConfig.observation = "webots"``): 1, 2 are 0; 3, 4, 5 are 0.3 · (forward,
    vertical, lateral) speed; 6, 7 are roll / π and pitch / π; each joint's angle is
    normalised as theirs (hip (q − 35°) / 80°, knee 1 − q / 75°, ankle q / 45°) and its speed
    is 0.5 · dt · q̇ over that scale.

    ## Rewards
    The default reward r^d of Roboschool, the sum of (each also in ``info`` as
    ``reward_<name>``; they add up to the reward):
    - ``alive``: +1 while torso height > the robot's threshold (Walker2d 0.8 m) and
      |pitch| < 1 rad, else −1;
    - ``progress``: change of the potential −(distance to target)/dt, where the robot's
      position is the root frame's origin (v0) or, in Walker2d v1, Roboschool's: the mean
      x, y of the robot's 17 "parts" (``ROBOSCHOOL_PARTS``: three points at the planar
      hinge on the floor, the torso's centre of mass, each leg segment's joint and centre
      of mass, and the floor itself). While walking it averages to the forward speed
      (m/s); when the torso tips back the hinge point moves forward, so a fall earns
      progress, as in Roboschool;
    - ``electricity``: −2 · mean|a · 0.1·q̇| − 0.1 · mean a² (a: the clipped action);
    - ``joints_at_limit``: −0.1 per joint with |normalised angle| > 0.99;
    - ``feet_collision``: −1 per foot touching something other than the floor (the
      Walker2d has no self-collision, so it is 0 there, as in pybullet_envs).
    Training-only rewards (the gait reward) live in ``bipedbench.rewards``, not here.

    ## Starting state
    Root at the robot's reset height, every joint at its nominal angle (Walker2d: 0) +
    uniform(−0.1, 0.1) rad, all velocities zero. Resets do not depend on history.

    ## Episode end
    - terminated: the alive term is negative (fallen), or the simulation became
      unstable (non-finite state or the simulator's own divergence flag; then
      ``info["sim_unstable"]`` is True, the observation is the last valid one and the
      reward is the alive penalty −1);
    - truncated: after 1000 steps (the ``TimeLimit`` wrapper of ``gymnasium.make``).

    ## Info
    ``reward_<term>`` for each term of r^d, ``joint_angles`` (6,) rad, ``foot_contacts``
    (2,) bool (right, left), ``sim_unstable`` (bool), ``x_position`` (m).

    ## Differences between the backends
    The model figures (masses, inertias, centres of mass, link lengths, joint ranges,
    actuator gains, friction coefficient) are identical — a test checks them. The
    dynamics are not: MuJoCo uses soft contacts and soft joint limits (default solver
    parameters), implicit-in-velocity integration and models joint armature; PyBullet
    uses hard LCP contacts with 5 solver iterations (Roboschool's setting), hard limits,
    no armature and caps joint speeds at 100 rad/s (its default). Scores from the two
    backends are therefore not comparable with each other; bipedbench reports the backend
    with every score.

    ## Version history
    - v2 (Atlas): the authors' Webots robot, body and all (``bipedbench/robots/atlas_v2.py``);
      its observation is the authors' (``WalkTaskConfig.observation = "webots"``: pitch and
      roll / π, their speeds' order, their joint normalisation and speed); v0, v1 unchanged.
    - v1 (Atlas): the authors' Webots servos, torque limits, reset, alive rule,
      electricity and feet-collision cost ("Atlas v1" above); v0 unchanged.
    - v2 (Walker2d only): v1 with PyBullet's robot built by PyBullet's MJCF importer
      (bit-identical to pybullet_envs' walker); MuJoCo unchanged.
    - v1 (Walker2d only): Roboschool's walker as above; ``joint_ranges`` kwarg.
    - v0: first release (paper's joint ranges, current-step contacts, electricity on the
      clipped action, exact capsule inertias, joint damping 0.1 and armature 0.01, the
      planar hinge at the torso centre, gravity 9.81, friction 0.8, progress measured at
      the torso).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(
        self,
        robot: str = "walker2d",
        backend: str = "mujoco",
        version: str = "v0",
        render_mode: str | None = None,
        perturbation: Perturbation | dict[str, Any] | None = None,
        **model_kwargs: Any,
    ) -> None:
        self.perturbation = p = Perturbation.from_value(perturbation)
        # Decided once: the step itself only pays for the run-time perturbations it has.
        self._perturbs_actions = bool(
            p.action_noise > 0 or p.action_latency or (p.push_impulse and p.push_steps)
        )
        if render_mode not in (None, *self.metadata["render_modes"]):
            modes = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        self.render_mode = render_mode
        model = self.perturbation.apply_to_model(ROBOTS.get(robot).model(version, **model_kwargs))
        self.robot_name = robot
        self.backend_name = backend
        self.version = version
        self.model_kwargs = dict(model_kwargs)
        self.robot = description = model.description
        # one frame per control step
        self.metadata = {**self.metadata, "render_fps": round(1.0 / description.control_dt)}
        self.backend = make_backend(backend, description, model.sim_settings)
        sites = description.site_index(model.task.progress_sites)
        self.task = WalkTask(
            model.task,
            description.joint_ranges(),
            description.control_dt,
            progress_site_index=sites if len(sites) else None,
            torque_limits=tuple(torque_limit(a) for a in description.actuators),
        )
        self.observation_space = gym.spaces.Box(-OBS_CLIP, OBS_CLIP, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        self._last_obs = np.zeros(OBS_DIM, dtype=np.float32)
        self._state: BipedState | None = None
        self._closed = False
        self._ended = False  # the last step terminated the episode
        self._t = 0  # control steps since reset
        self._pending: collections.deque[np.ndarray] = collections.deque()  # action latency
        self._warned = False

    @property
    def dt(self) -> float:
        """Control step, s."""
        return self.robot.control_dt

    @property
    def state(self) -> BipedState:
        """The backend state after the last reset or step."""
        if self._state is None:
            raise RuntimeError("call reset() first")
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if self._closed:
            raise RuntimeError("this env is closed; make a new one (gymnasium.make)")
        super().reset(seed=seed)
        options = dict(options or {})
        joint_angles = options.pop("joint_angles", None)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; known: joint_angles")
        if joint_angles is None:
            start = self.task.sample_reset_pose(self.np_random)
        else:
            start = np.asarray(joint_angles, dtype=float)
            if start.shape != (ACTION_DIM,) or not np.isfinite(start).all():
                raise ValueError(f"joint_angles must be 6 finite angles (rad), got {joint_angles}")
        state = self.backend.reset(start)
        self._ended = self._warned = False
        self._t = 0
        self._pending = collections.deque(
            np.zeros(ACTION_DIM) for _ in range(self.perturbation.action_latency)
        )
        self._state = state
        self._last_obs = self.task.reset(state)
        info = self._info(state, (0.0,) * len(DEFAULT_TERMS), unstable=False)
        return self._last_obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._closed:
            raise RuntimeError("this env is closed; make a new one (gymnasium.make)")
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if self._ended and not self._warned:
            self._warned = True  # once per episode
            warnings.warn(
                "step() after the episode terminated: the robot has fallen (or the simulation "
                "failed) and the steps after it are not part of the task; call reset()",
                stacklevel=2,
            )
        a = validate_action(action)
        if self._perturbs_actions:
            a = self._perturb_action(a)
        state = self.backend.step(self.task.action_signs(a))
        self._state = state
        obs, terms = self.task.step(state, a)
        reward = float(sum(terms))
        # Every state quantity enters the observation or the reward: NaN/inf shows there.
        if state.diverged or not math.isfinite(reward + float(obs.sum())):
            terms = (-1.0,) + (0.0,) * (len(DEFAULT_TERMS) - 1)
            self._ended = True
            return self._last_obs.copy(), -1.0, True, False, self._info(state, terms, unstable=True)
        if self.perturbation.obs_noise > 0:
            noise = self.np_random.normal(0.0, self.perturbation.obs_noise, OBS_DIM)
            obs = np.clip(obs + noise, -OBS_CLIP, OBS_CLIP).astype(np.float32)
        self._last_obs = obs
        terminated = self.task.terminated(terms)
        self._ended = terminated
        return obs, reward, terminated, False, self._info(state, terms, unstable=False)

    def _perturb_action(self, a: np.ndarray) -> np.ndarray:
        """Action noise, latency and the scheduled push of the coming step."""
        p = self.perturbation
        self._t += 1
        if p.action_noise > 0:
            a = np.clip(a + self.np_random.normal(0.0, p.action_noise, ACTION_DIM), -1.0, 1.0)
        if p.action_latency:
            self._pending.append(a)
            a = self._pending.popleft()
        if p.push_impulse and self._t in p.push_steps:
            self.backend.push(np.array([p.push_impulse, 0.0, 0.0]))
        return a

    def _info(self, state: BipedState, terms: tuple[float, ...], unstable: bool) -> dict[str, Any]:
        info: dict[str, Any] = dict(zip(_REWARD_KEYS, terms, strict=True))
        info["joint_angles"] = state.joint_pos
        info["foot_contacts"] = state.foot_contact
        info["sim_unstable"] = unstable
        info["x_position"] = float(state.torso_pos[0])
        return info

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: a (480, 640, 3) uint8 side view of the robot,
        the camera tracking the root along x (MuJoCo: its renderer, headless through EGL;
        PyBullet: TinyRenderer, software). ``None`` without a render mode."""
        if self.render_mode is None:
            return None
        if self._closed:
            raise RuntimeError("this env is closed; make a new one (gymnasium.make)")
        x = float(self.state.torso_pos[0]) if self._state is not None else 0.0
        top = self._robot_top()
        # the whole robot, feet to head, with a margin (Atlas' head is 0.9 m above its root)
        target = np.array([x, 0.0, 0.45 * top])
        return self.backend.render(640, 480, target, 1.9 * top + 0.5, -10.0)

    def _robot_top(self) -> float:
        """The highest body frame of the robot in its reset pose, + 0.15 m (a head's or a
        torso's reach above its frame); computed once."""
        if getattr(self, "_top", None) is None:
            self._top = self.robot.root.pos[2] + 0.15
            if hasattr(self.backend, "link_poses"):
                snapshot = self.backend.snapshot()
                self.backend.reset(np.asarray(self.task.config.reset_joint_pos, float))
                frames = self.backend.link_poses()
                self.backend.restore(snapshot)
                self._top = max(float(p[2]) for p, _ in frames.values()) + 0.15
        return self._top

    def snapshot(self) -> EnvSnapshot:
        """An exact copy of the current state (simulator and task); see :meth:`restore`."""
        return EnvSnapshot(
            robot=self.robot.name,
            backend=self.backend.snapshot(),
            z0=self.task.z0,
            potential=self.task.potential,
            observed_contacts=self.task.observed_contacts.copy(),
            last_obs=self._last_obs.copy(),
        )

    def restore(self, snapshot: EnvSnapshot) -> None:
        """Returns to ``snapshot``; the same actions then reproduce the same steps exactly.

        The step counter of Gymnasium's ``TimeLimit`` wrapper is not part of the env. A
        snapshot of another robot or from another simulator is a ``ValueError``.
        """
        if snapshot.robot != self.robot.name:
            raise ValueError(f"cannot restore a {snapshot.robot} snapshot into {self.robot.name}")
        self.backend.restore(snapshot.backend)
        self.task.z0 = snapshot.z0
        self.task.potential = snapshot.potential
        self.task.observed_contacts = snapshot.observed_contacts.copy()
        self._last_obs = snapshot.last_obs.copy()
        self._state = self.backend.state()
        self._ended = self._warned = False

    def snapshot_to_arrays(self, snapshot: EnvSnapshot) -> dict[str, np.ndarray]:
        """``snapshot`` as plain arrays (e.g. for a checkpoint): an identical env in another
        process turns them back into it with :meth:`snapshot_from_arrays`."""
        if snapshot.robot != self.robot.name:
            raise ValueError(f"a {snapshot.robot} snapshot is not this {self.robot.name} env's")
        return {
            "backend": self.backend.snapshot_to_array(snapshot.backend),
            "task": np.array([snapshot.z0, snapshot.potential], np.float64),
            "observed_contacts": np.asarray(snapshot.observed_contacts).copy(),
            "last_obs": np.asarray(snapshot.last_obs).copy(),
        }

    def snapshot_from_arrays(self, arrays: Mapping[str, np.ndarray]) -> EnvSnapshot:
        """The snapshot :meth:`snapshot_to_arrays` wrote, restorable into this env."""
        try:
            z0, potential = (float(x) for x in np.asarray(arrays["task"], np.float64))
            return EnvSnapshot(
                robot=self.robot.name,
                backend=self.backend.snapshot_from_array(np.asarray(arrays["backend"])),
                z0=z0,
                potential=potential,
                observed_contacts=np.asarray(arrays["observed_contacts"]).copy(),
                last_obs=np.asarray(arrays["last_obs"]).copy(),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"not a snapshot of this env: {exc}") from None

    def close(self) -> None:
        """Releases the simulator; later ``reset``/``step`` calls raise. Idempotent."""
        if not self._closed:
            self._closed = True
            self.backend.close()


def validate_action(action: Any) -> np.ndarray:
    """The action as a (6,) float64 array clipped to [-1, 1]; bad input raises ValueError."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
    # The sum is NaN or inf iff an entry is (one reduction instead of isfinite + all).
    if not math.isfinite(a.sum()) and not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return np.minimum(np.maximum(a, -1.0), 1.0)


def make(
    registered: tuple[str, str, str] | None = None,
    robot: str = "walker2d",
    backend: str = "mujoco",
    version: str = "v0",
    reward: str | None = None,
    **model_kwargs: Any,
) -> gym.Env:
    """The entry point of every registered id: a :class:`BipedEnv`, wrapped in
    :class:`bipedbench.envs.wrappers.GaitReward` when ``reward`` names a training reward spec
    (``gym.make(id, reward="paper")``; the env's ``info`` terms stay r^d).

    ``registered`` is the id's (robot, backend, version): kwargs that contradict it
    (``gym.make("bipedbench/Walker2d-mujoco-v2", robot="atlas")``) are an error."""
    if registered is not None:
        given = {"robot": robot, "backend": backend, "version": version}
        for (name, value), fixed in zip(given.items(), registered, strict=True):
            if value != fixed:
                eid = env_id(*registered)
                raise ValueError(
                    f"{eid} is {name} {fixed!r}; it cannot be made with {name}={value!r}"
                )
    env = BipedEnv(robot, backend, version, **model_kwargs)
    if reward is None:
        return env
    from bipedbench.envs.wrappers import GaitReward

    try:
        return GaitReward(env, reward)
    except ValueError:
        env.close()
        raise


__all__ = [
    "BipedEnv",
    "EnvSnapshot",
    "env_id",
    "make",
    "register_envs",
    "registered_env_ids",
    "validate_action",
]
