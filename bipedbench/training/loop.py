"""The training loop: the paper's protocol, logging, evaluation, checkpoints, resume.

Per episode: reset (seeded from (seed, episode)), act (uniform random for the first
``start_steps`` steps, then π(s) + N(0, σ) clipped to [-1, 1]), feed every step through the
reward shaper, store the shaped reward, apply the shaper's corrections to stored transitions.
At the episode's end: the shaper's final corrections, then as many updates as the episode had
steps (once ``start_steps`` steps are done), one row in ``train.csv``. Every ``eval_every``
steps (and at the last step) the deterministic policy is evaluated on r^d in a separate env.
At the first episode end every ``checkpoint_every`` steps (and at the last step if an episode
ends there) the whole state — agent, replay buffer, RNG states, counters — is saved, so
``resume`` continues exactly as if never stopped. Checkpoints are only taken at episode ends:
there the environment is about to be reset from its own seed, so no simulator state is needed.
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch
from bipedbench.agents.contract import check_agent, check_update_result
from bipedbench.analysis.walking import criteria_for_env
from bipedbench.rewards.spec import make_shaper, parse_reward_spec
from bipedbench.training.buffer import ReplayBuffer
from bipedbench.training.checkpoint import (
    CheckpointError,
    CsvLog,
    load_checkpoint,
    read_json,
    save_checkpoint,
    save_tensors,
    write_json,
)
from bipedbench.training.config import ConfigError, EnvConfig, RunConfig, from_dict, to_jsonable
from bipedbench.training.environment import (
    ActionScaler,
    ObsWindow,
    episode_seed,
    gym_id,
    make_env,
    resolve_version,
)
from bipedbench.training.evaluation import evaluate
from bipedbench.training.progress import LearningEta, progress_bar
from bipedbench.training.provenance import environment_info
from bipedbench.training.q_error_probe import QErrorProbe, q_error_problems
from bipedbench.training.runs import (  # noqa: F401  (read_run_config: this module's API too)
    RunDirError,
    load_policy,
    read_run_config,
    resolve_device,
)
from bipedbench.training.threads import (
    ThreadTuner,
    candidate_counts,
    parse_threads,
    usable_cores,
)

TRAIN_STREAM = 0
CHECKPOINT_FORMAT = 1
UPDATE_CHUNK = 1000  # batches sampled and moved to the device at once
EVAL_COLUMNS = [
    "step",
    "mean_return",
    "std_return",
    "mean_length",
    "min_return",
    "max_return",
    "walks",
    "mean_displacement",
    "mean_right_heel_strikes",
    "time_limit",
    "wall_time",
]
TRAIN_COLUMNS = [
    "step",
    "episode",
    "length",
    "return",
    "env_return",
    "updates",
    "critic_loss",
    "actor_loss",
    "q_mean",
    "steps_per_s",
    "threads",
    "wall_time",
]


@dataclass
class LoopState:
    """Counters that a checkpoint restores."""

    step: int = 0
    episode: int = 0
    best_return: float | None = None
    best_step: int | None = None
    best_walks: float | None = None
    elapsed: float = 0.0
    last_checkpoint: int = 0
    last_eval: float | None = None


@dataclass
class Played:
    """One episode played with the frozen policy, its updates not yet done."""

    ids: list[int]
    """Buffer id of each transition of the episode."""
    totals: dict[str, float]
    """Training and env return, and each reward term's total."""
    done: bool = False
    """Whether the episode ended (False: the step budget ran out first)."""
    t_start: float = field(default_factory=time.perf_counter)


class Trainer:
    """Builds everything a run needs from a :class:`RunConfig`; nothing is written yet.

    Every invalid input (agent, environment, reward, numbers) raises here, before a run
    directory exists. Then :meth:`start` (new run) or :meth:`resume`, and :meth:`run`.
    """

    def __init__(self, config: RunConfig, threads: int | str | None = None) -> None:
        """``threads``: torch CPU threads for the run, ``"auto"`` (measured by timing
        updates, :mod:`bipedbench.training.threads`) or ``None`` (torch's current setting)."""
        config.validate()
        threads = parse_threads(threads)
        self.threads = threads
        self.device = resolve_device(config.device)
        agent_cls = get_agent(config.agent)
        self.agent_config = from_dict(
            agent_cls.config_class, config.agent_config, f"agent {config.agent}"
        )
        train = config.train.resolved(None if config.env.env else config.env.robot)
        if config.env.env:
            env = EnvConfig(None, None, config.env.env, env_kwargs=config.env.env_kwargs)
        else:
            env = resolve_version(config.env)
        self.config = RunConfig(
            agent=config.agent,
            agent_config=to_jsonable(self.agent_config),
            train=train,
            env=env,
            reward=config.reward or ("default" if config.env.env else "paper"),
            device=config.device,
            matmul_precision=config.matmul_precision,
            flush_denormal=config.flush_denormal,
        )
        # The reward spec, parsed once: the shaper, the gait check and --q-error's offset.
        self.reward_spec = parse_reward_spec(self.config.reward)
        self.shaper = make_shaper(self.reward_spec)
        self.env = make_env(env)
        self.eval_env = make_env(env)
        if self.reward_spec.has_gait_terms:
            _, info = self.env.reset(seed=train.seed)
            missing = [k for k in ("foot_contacts", "joint_angles") if k not in info]
            if missing:
                self.env.close()
                self.eval_env.close()
                raise ConfigError(
                    f"--reward {self.config.reward} has gait terms, which need "
                    f"info[{missing[0]!r}] (bipedbench's robot envs report it); "
                    f"{gym_id(env)} does not: use --reward default or paper_rd"
                )
        if train.tensorboard and importlib.util.find_spec("tensorboard") is None:
            raise ConfigError(
                "--tensorboard needs the tensorboard package: pip install 'bipedbench[tensorboard]'"
            )
        if config.train.log_rerun and not hasattr(self.eval_env.unwrapped, "robot"):
            raise ConfigError("--log-rerun needs a bipedbench env (--backend/--robot), not --env")
        self.obs_dim = self.env.observation_space.shape[0]
        self.act_dim = self.env.action_space.shape[0]
        self.scale = ActionScaler(self.env.action_space)
        # Process-wide, like torch.set_num_threads: the settings hold for every update.
        torch.set_float32_matmul_precision(config.matmul_precision)
        torch.set_flush_denormal(config.flush_denormal)
        self.tuner: ThreadTuner | None = None
        if isinstance(threads, int):
            torch.set_num_threads(threads)
        elif threads == "auto" and self.device.type == "cpu":
            self.tuner = ThreadTuner(candidate_counts(usable_cores()))
        torch.manual_seed(train.seed)
        self.agent = agent_cls(self.obs_dim, self.act_dim, self.agent_config, self.device)
        check_agent(config.agent, self.agent, self.obs_dim, self.act_dim)
        self._update_checked = False
        self.buffer = ReplayBuffer(train.buffer_size, self.obs_dim, self.act_dim, self.agent.window)
        self.rng = np.random.default_rng(train.seed)
        self.q_probe: QErrorProbe | None = None
        if train.q_error:
            problems = q_error_problems(
                self.env, self.agent, gym_id(env), config.agent, self.config.reward,
                self.reward_spec.has_gait_terms,
            )  # fmt: skip
            if problems:
                raise ConfigError("--q-error: " + "; ".join(problems))
            self.q_probe = QErrorProbe(
                train,
                self.env,
                lambda: make_env(self.config.env),
                getattr(self.agent_config, "gamma", 0.99),
                self.reward_spec.offset,
                self.scale,
                self.device,
            )
        self.state = LoopState()
        self.run_dir: Path | None = None
        # A seed of a batched run (training/batched.py) draws its updates' noise from its
        # own generator, which its checkpoints save instead of torch's global one.
        self.update_generator: torch.Generator | None = None
        self.log_prefix = ""
        self._eta: LearningEta | None = None  # set by run()

    # --- run directory ----------------------------------------------------------------
    def start(self, run_dir: Path) -> None:
        """Creates a new run directory (it must not exist or be empty) with config.json."""
        if run_dir.exists() and not run_dir.is_dir():
            raise RunDirError(f"{run_dir} is a file, not a directory; choose another --out")
        if run_dir.exists() and any(run_dir.iterdir()):
            raise RunDirError(
                f"{run_dir} already exists and is not empty; choose another --out, "
                f"or continue that run with --resume {run_dir}"
            )
        run_dir.mkdir(parents=True, exist_ok=True)
        self.run_dir = run_dir
        self._write_config(extra={"command": sys.argv, "started": time.strftime("%FT%T%z")})
        self._open_logs()

    def _write_config(self, extra: Mapping[str, Any]) -> None:
        assert self.run_dir is not None
        path = self.run_dir / "config.json"
        previous = read_json(path) if path.exists() else {}
        data = {
            **previous,
            "run": self.config.to_dict(),
            "gym_id": gym_id(self.config.env),
            "device": str(self.device),
            # torch CPU threads asked for (a number, "auto" or null = torch's own); a fixed
            # number is what makes a run bit-reproducible
            "threads": self.threads,
            # the thresholds of evaluations.csv's `walks` (this robot's, analysis/walking.py)
            "walk_criteria": criteria_for_env(self.eval_env).to_dict(),
            **environment_info(),
            **extra,
        }
        write_json(path, data)

    def _open_logs(self) -> None:
        assert self.run_dir is not None
        self.eval_log = CsvLog(self.run_dir / "evaluations.csv", EVAL_COLUMNS)
        self.train_log = CsvLog(self.run_dir / "train.csv", TRAIN_COLUMNS)
        self.tensorboard = None
        if self.config.train.tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            # A resumed run drops the events after its checkpoint, as the CSVs drop rows.
            self.tensorboard = SummaryWriter(
                str(self.run_dir / "tensorboard"),
                purge_step=self.state.step + 1 if self.state.step else None,
            )
        if self.q_probe is not None:
            self.q_probe.open_log(self.run_dir)

    def finished(self, run_dir: Path) -> bool:
        """Whether ``run_dir`` already completed at least this config's number of steps."""
        summary = run_dir / "summary.json"
        return summary.is_file() and read_json(summary).get("steps", 0) >= self.config.train.steps

    def resume(self, run_dir: Path) -> None:
        """Restores the newest checkpoint of ``run_dir``; later log rows are dropped."""
        tensors, meta = load_checkpoint(run_dir)
        if meta.get("format") != CHECKPOINT_FORMAT or meta.get("agent") != self.config.agent:
            raise CheckpointError(f"{run_dir}: checkpoint does not belong to this run config")
        try:
            self.agent.load_state_dict(tensors["agent"])
            self.buffer.load_state_dict(tensors["buffer"])
            torch.set_rng_state(tensors["torch_rng"])
            if self.device.type == "cuda" and "cuda_rng" in tensors:
                torch.cuda.set_rng_state_all(list(tensors["cuda_rng"]))
            self.rng.bit_generator.state = meta["numpy_rng"]
            self.state = from_dict(LoopState, meta["loop"], "loop")
        except (KeyError, ValueError, TypeError, RuntimeError) as exc:
            raise CheckpointError(f"{run_dir}: checkpoint cannot be restored: {exc!r}") from None
        if self.config.train.steps < self.state.step:
            raise ConfigError(
                f"{run_dir} is at step {self.state.step}; --steps {self.config.train.steps} "
                "would go back in time"
            )
        self.run_dir = run_dir
        self._write_config(extra={f"resumed_at_step_{self.state.step}": time.strftime("%FT%T%z")})
        self._open_logs()
        self.eval_log.truncate_after(self.state.step)
        self.train_log.truncate_after(self.state.step)
        if self.q_probe is not None:
            assert self.q_probe.log is not None
            self.q_probe.log.truncate_after(self.state.step)
            if "q_error_reservoir" in tensors:
                try:
                    self.q_probe.load(tensors["q_error_reservoir"], meta["q_error_rngs"])
                except (KeyError, ValueError, TypeError, IndexError, AttributeError) as exc:
                    raise CheckpointError(
                        f"{run_dir}: the checkpoint's --q-error states cannot be restored: {exc}"
                    ) from None
            else:  # a checkpoint without it (an older bipedbench, or a backend that cannot)
                warnings.warn(
                    f"{run_dir}: the checkpoint has no --q-error states; the reservoir refills "
                    f"from step {self.state.step}, so later true-Q states are drawn from the "
                    "transitions after it only",
                    stacklevel=2,
                )

    def _save_checkpoint(self) -> None:
        assert self.run_dir is not None
        tensors: dict[str, Any] = {
            "agent": self.agent.state_dict(),
            "buffer": self.buffer.state_dict(),
            "torch_rng": torch.get_rng_state(),
        }
        if self.device.type == "cuda":
            tensors["cuda_rng"] = torch.cuda.get_rng_state_all()
        if self.update_generator is not None:  # a seed of a batched run: its own stream
            key = "cuda_rng" if self.update_generator.device.type == "cuda" else "torch_rng"
            state = self.update_generator.get_state()
            tensors[key] = [state] if key == "cuda_rng" else state
        meta = {
            "format": CHECKPOINT_FORMAT,
            "agent": self.config.agent,
            "numpy_rng": self.rng.bit_generator.state,
            "loop": asdict(self.state),
        }
        probe_state = None if self.q_probe is None else self.q_probe.state()
        if probe_state is not None:
            tensors["q_error_reservoir"], meta["q_error_rngs"] = probe_state
        save_checkpoint(self.run_dir, self.state.step, tensors, meta)
        if self.tensorboard is not None:
            self.tensorboard.flush()

    # --- the loop ---------------------------------------------------------------------
    def run(self, progress: bool = True) -> list[dict[str, str]]:
        """Trains until ``train.steps``; returns the rows of ``evaluations.csv``."""
        if self.run_dir is None:
            raise RuntimeError("call start(run_dir) or resume(run_dir) before run()")
        # Without a live bar (disabled, or output to a file), one line per evaluation.
        progress = progress and sys.stdout.isatty()
        steps, start = self.config.train.steps, self.config.train.start_steps
        with progress_bar(progress, steps, self.state.step, start) as bar:
            self.begin(
                log_lines=not progress, bar=bar, eta=LearningEta(steps, self.state.step, start)
            )
            while self.state.step < self.config.train.steps:
                played = self.play_episode()
                if played.done:
                    updates = self.updates_earned(played)
                    metrics = self._train(updates) if updates else {}
                    self.close_episode(played, updates, metrics)
        return self.finish()

    # --- the episode protocol: run() drives it, and so does training/batched.py ----------
    def begin(
        self,
        t0: float | None = None,
        log_lines: bool = True,
        bar: Callable[[int, float | None], None] | None = None,
        eta: LearningEta | None = None,
    ) -> None:
        """Before the first :meth:`play_episode`: the wall clock (``t0``, a
        ``time.perf_counter()`` value; default: now minus the time already trained), a line
        per evaluation or not, the progress ``bar(step, last_eval)`` and the time left."""
        self._t0 = time.perf_counter() - self.state.elapsed if t0 is None else t0
        self._log_lines = log_lines
        self._bar = bar or (lambda step, last_eval: None)
        self._eta = eta

    def finish(self) -> list[dict[str, str]]:
        """The final checkpoint (if the budget ended inside an episode) and summary.json."""
        st = self.state
        if st.last_checkpoint < st.step:
            # The budget ran out inside an episode: checkpoint anyway, so that `--policy
            # last` is the final policy and `--resume --steps` can extend the run (a
            # resumed run starts a new episode; this one counts as ended).
            st.episode += 1
            st.last_checkpoint, st.elapsed = st.step, self.wall_time()
            self._save_checkpoint()
        summary = {
            "steps": st.step,
            "best_return": st.best_return,
            "best_step": st.best_step,
            "best_walks": st.best_walks,
        }
        if self.q_probe is not None:
            summary["q_error_last_50k"] = self.q_probe.summary(st.step)
        write_json(self.run_dir / "summary.json", {**summary, "wall_time": self.wall_time()})
        if self.tensorboard is not None:
            self.tensorboard.close()
        if self.q_probe is not None:
            self.q_probe.close()
        return self.eval_log.rows()

    def wall_time(self) -> float:
        """Seconds this run has trained, across resumes."""
        return time.perf_counter() - self._t0

    def play_episode(self) -> Played:
        """Acts until the episode ends or the budget is spent. The hooks of the episode's
        last step (evaluation, Q measurement, checkpoint) wait for :meth:`close_episode`, which
        runs after the episode's updates."""
        cfg, st, buffer = self.config.train, self.state, self.buffer
        obs, _ = self.env.reset(seed=episode_seed(cfg.seed, TRAIN_STREAM, st.episode))
        self.shaper.reset()
        buffer.start_episode(obs)
        window = ObsWindow(self.agent.window, self.obs_dim)
        window.reset(obs)
        played = Played(ids=[], totals={"return": 0.0, "env_return": 0.0})
        while st.step < cfg.steps:
            if st.step < cfg.start_steps:
                action = self.rng.uniform(-1.0, 1.0, self.act_dim)
            else:
                noise = self.rng.normal(0.0, cfg.expl_noise, self.act_dim)
                action = np.clip(self.agent.act(window.value) + noise, -1.0, 1.0)
            if self.q_probe is not None:
                self.q_probe.offer(action, window.value)
            next_obs, env_reward, terminated, truncated, info = self.env.step(self.scale(action))
            shaped = self.shaper.step(float(env_reward), info)
            terminated = bool(terminated) or shaped.terminate
            done = terminated or bool(truncated)
            ids, totals = played.ids, played.totals
            ids.append(buffer.add(action, shaped.reward, next_obs, terminated, bool(truncated)))
            window.push(next_obs)
            st.step += 1
            totals["return"] += shaped.reward + self._correct(ids, shaped.corrections)
            totals["env_return"] += float(env_reward)
            _add_terms(totals, shaped.terms, info)
            if done:
                totals["return"] += self._correct(ids, self.shaper.end_episode())
                played.done = True
                return played
            self._after_step()
        return played

    def updates_earned(self, played: Played) -> int:
        """Updates the ended episode earns: its length, once ``start_steps`` are done."""
        cfg = self.config.train
        if self.state.step >= cfg.start_steps and len(self.buffer) >= cfg.batch_size:
            return len(played.ids)
        return 0

    def close_episode(self, played: Played, updates: int, metrics: Mapping[str, float]) -> None:
        """After the episode's updates: its train.csv row, then the last step's hooks."""
        self._end_episode(len(played.ids), played.totals, played.t_start, updates, metrics)
        self._after_step()
        cfg, st = self.config.train, self.state
        if st.step - st.last_checkpoint >= cfg.checkpoint_every or st.step == cfg.steps:
            st.last_checkpoint = st.step
            st.elapsed = self.wall_time()
            self._save_checkpoint()

    def _after_step(self) -> None:
        cfg, st = self.config.train, self.state
        if st.step == cfg.start_steps and self._eta is not None:
            self._eta.update(st.step)
        if st.step % cfg.eval_every == 0 or st.step == cfg.steps:
            self._evaluate()
        if self.q_probe is not None:
            self.q_probe.after_step(st.step, self.buffer, cfg.batch_size, self.agent)
        if st.step % 200 == 0:
            self._bar(st.step, st.last_eval)

    def _correct(self, ids: list[int], corrections: tuple[np.ndarray, np.ndarray]) -> float:
        """Applies shaper corrections (episode step indices → buffer ids); returns their sum."""
        steps, deltas = corrections
        if len(steps) == 0:
            return 0.0
        self.buffer.add_to_rewards(np.asarray(ids, np.int64)[np.asarray(steps)], deltas)
        return float(np.sum(deltas))

    def _end_episode(
        self,
        length: int,
        totals: dict[str, float],
        t_start: float,
        updates: int,
        metrics: Mapping[str, float],
    ) -> None:
        st = self.state
        st.episode += 1
        self._log_row(
            self.train_log,
            "train",
            {
                "step": st.step,
                "episode": st.episode,
                "length": length,
                "updates": updates,
                **totals,
                **metrics,
                # acting and training together: the rate a whole run progresses at
                "steps_per_s": length / max(time.perf_counter() - t_start, 1e-9),
                "threads": torch.get_num_threads(),
                "wall_time": self.wall_time(),
            },
        )

    def _log_row(self, log: CsvLog, prefix: str, row: Mapping[str, Any]) -> None:
        """A CSV row, and with ``--tensorboard`` its numbers as scalars at its step."""
        log.append(row)
        if self.tensorboard is not None:
            for key, value in row.items():
                if key != "step" and isinstance(value, int | float) and math.isfinite(value):
                    self.tensorboard.add_scalar(f"{prefix}/{key}", value, row["step"])

    def _train(self, updates: int) -> dict[str, float]:
        """``updates`` agent updates on freshly sampled batches; mean metrics (one sync)."""
        batch_size, device = self.config.train.batch_size, self.device
        sums: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        for first in range(0, updates, UPDATE_CHUNK):
            n = min(UPDATE_CHUNK, updates - first)
            arrays = self.buffer.sample(n * batch_size, self.rng)
            tensors = {
                k: torch.from_numpy(np.ascontiguousarray(v, np.float32)).to(
                    device, non_blocking=True
                )
                for k, v in arrays.items()
            }

            def update(j: int, tensors: dict[str, torch.Tensor] = tensors) -> None:
                part = slice(j * batch_size, (j + 1) * batch_size)
                metrics = self.agent.update(Batch(**{k: v[part] for k, v in tensors.items()}))
                if not self._update_checked:
                    check_update_result(self.config.agent, metrics)
                    self._update_checked = True
                for key, value in metrics.items():
                    sums[key] = sums[key] + value if key in sums else value
                    counts[key] = counts.get(key, 0) + 1

            if self.tuner is not None:
                self.tuner.run(n, update)
            else:
                for j in range(n):
                    update(j)
        return {key: float((sums[key] / counts[key]).item()) for key in sums}

    def _evaluate(self) -> None:
        cfg, st = self.config.train, self.state
        result = evaluate(self.agent, self.eval_env, cfg.eval_episodes, cfg.seed)
        self._log_row(
            self.eval_log,
            "eval",
            {
                "step": st.step,
                "mean_return": result.mean_return,
                "std_return": result.std_return,
                "mean_length": result.mean_length,
                "min_return": float(result.returns.min()),
                "max_return": float(result.returns.max()),
                # fraction of episodes that walk (analysis.walking); empty for other envs
                "walks": _blank_nan(result.walks_fraction),
                "mean_displacement": _blank_nan(result.mean_displacement),
                "mean_right_heel_strikes": _blank_nan(result.mean_right_heel_strikes),
                # fraction of episodes that reached the time limit (the rest fell)
                "time_limit": _blank_nan(result.time_limit_fraction),
                "wall_time": self.wall_time(),
            },
        )
        st.last_eval = result.mean_return
        if st.best_return is None or result.mean_return > st.best_return:
            st.best_return, st.best_step = result.mean_return, st.step
            st.best_walks = None if math.isnan(result.walks_fraction) else result.walks_fraction
            save_best_policy(
                self.run_dir, self.config.agent, self.agent, st.step, result.mean_return
            )
            if cfg.log_rerun and self.run_dir is not None:
                self._log_rerun(st.step)
        self._bar(st.step, st.last_eval)
        if getattr(self, "_log_lines", False):
            walks = f", {result.walks_text()}" if result.verdicts else ""
            print(
                f"{self.log_prefix}step {st.step:,}/{cfg.steps:,}: return "
                f"{result.mean_return:.1f} ± "
                f"{result.std_return:.1f}, length {result.mean_length:.0f}{walks}; best "
                f"{st.best_return:.1f} at step {st.best_step:,}; {self.wall_time() / 60:.1f} min"
                + self._eta_text(),
                flush=True,
            )

    def _eta_text(self) -> str:
        left = None if self._eta is None else self._eta.seconds_left(self.state.step)
        return "" if left is None else f", ETA {left / 60:.0f} min"

    def _log_rerun(self, step: int) -> None:
        """One rerun recording of the best policy's first evaluation episode."""
        from bipedbench.rollouts.rerun_log import log_rollout
        from bipedbench.training.evaluation import EVAL_STREAM, AgentPolicy

        (self.run_dir / "rerun").mkdir(exist_ok=True)
        log_rollout(
            self.eval_env,
            AgentPolicy(self.agent, self.eval_env),
            self.run_dir / "rerun" / f"best_step{step}.rrd",
            seed=episode_seed(self.config.train.seed, EVAL_STREAM, 0),
            policy_name=f"{self.config.agent} best @ step {step}",
        )


def save_best_policy(
    run_dir: Path | None, agent_name: str, agent: Any, step: int, ret: float
) -> None:
    """``best_policy.pt`` (agent state) and ``best_policy.json`` (where it came from)."""
    assert run_dir is not None
    save_tensors(run_dir / "best_policy.pt", {"agent": agent.state_dict()})
    write_json(
        run_dir / "best_policy.json", {"agent": agent_name, "step": step, "mean_return": ret}
    )


def _add_terms(
    totals: dict[str, float], terms: Mapping[str, float], info: Mapping[str, Any]
) -> None:
    """Per-episode totals of the shaper's terms and of the env's ``reward_<term>`` infos."""
    for name, value in terms.items():
        totals[f"term_{name}"] = totals.get(f"term_{name}", 0.0) + float(value)
    for key, value in info.items():
        if key.startswith("reward_") and np.ndim(value) == 0:
            with contextlib.suppress(TypeError, ValueError):
                totals[f"env_{key}"] = totals.get(f"env_{key}", 0.0) + float(value)


def _blank_nan(value: float) -> float | str:
    return "" if math.isnan(value) else value
