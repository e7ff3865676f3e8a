"""The training callback: validation, best model and checkpoints at rollout boundaries.

Why at the start of a rollout: the model has then been updated on every step counted in
``num_timesteps``, so the step a checkpoint or an evaluation is labelled with is the step of
its weights; and the evaluation is written to TensorBoard at that same step (one logger dump
right after it), so console and TensorBoard agree. A checkpoint is also written when
training ends, so every run, however short, holds one to resume from.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._deps import require_rl

require_rl("agents.callbacks (training)")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from .agent import ResidualAgent, snapshot_normalizer  # noqa: E402
from .checkpoints import save_checkpoint  # noqa: E402
from .evaluate import compare, score  # noqa: E402
from .seeds import VALIDATION_ROAD_SEEDS  # noqa: E402

EVAL_REPORT_KEYS = ("improvement_vs_madrc", "force_rms_ratio_vs_madrc", "J_agent_mean",
                    "J_madrc_mean", "bump_ptp_not_worse")
"""The validation figures handed to ``on_eval`` (besides ``step``, ``score``, ``best_score``)."""


class TrainingCallback(BaseCallback):
    """Every ``eval_freq`` steps: the bar's figures on the validation seeds, the best model
    kept as ``<out>/best.*``; every ``checkpoint_freq`` steps and at the end: a checkpoint.
    A fresh run is evaluated at step 0 too (the untrained residual: exactly the baseline).

    ``state``: the run's state dict (``last_eval_step``, ``last_checkpoint_step``,
    ``best_score``, ``validation_references``), saved by ``save_state`` after each event.
    ``on_eval``: called with each validation's figures once they are saved (a sweep's trial
    reports them to Ray Tune)."""

    def __init__(self, cfg: Any, out: Path, env_kwargs: dict[str, Any], state: dict[str, Any],
                 save_state: Callable[[], None], log: Callable[[str], None] = print,
                 on_eval: Callable[[dict[str, Any]], None] | None = None) -> None:
        super().__init__()
        self.cfg, self.out, self.env_kwargs = cfg, out, env_kwargs
        self.state, self.save_state, self.log = state, save_state, log
        self.on_eval = on_eval
        self.seeds = VALIDATION_ROAD_SEEDS[:cfg.eval_seeds]

    def _on_training_start(self) -> None:
        if self.model.num_timesteps == 0:
            self.log(f"[eval] step 0: the untrained policy on {len(self.seeds)} validation "
                     "roads (and the passive and base references, once) ...")
            self.evaluate()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        self._periodic()

    def _on_training_end(self) -> None:
        if self.model.num_timesteps - self.state["last_eval_step"] >= self.cfg.eval_freq:
            self.evaluate()
        self.checkpoint()  # always: a short run has one too, and it holds the final weights

    def _periodic(self) -> None:
        steps = self.model.num_timesteps
        if steps - self.state["last_eval_step"] >= self.cfg.eval_freq:
            self.evaluate()
        if steps - self.state["last_checkpoint_step"] >= self.cfg.checkpoint_freq:
            self.checkpoint()

    def checkpoint(self) -> None:
        save_checkpoint(self.model, self.model.get_env(), self.out / "checkpoints",
                        with_buffer=self.cfg.algo != "ppo")
        self.state["last_checkpoint_step"] = self.state["steps"] = int(self.model.num_timesteps)
        self.save_state()

    def evaluate(self) -> None:
        step = int(self.model.num_timesteps)
        self.state["last_eval_step"] = self.state["steps"] = step
        agent = ResidualAgent(self.model, snapshot_normalizer(self.model.get_env()),
                              self.cfg.algo, self.env_kwargs,
                              obs_filter_alpha=self.cfg.obs_filter_alpha)
        res = compare(agent, self.env_kwargs, self.seeds, bump_seed=self.seeds[0],
                      references=self.state.get("validation_references"))
        self.state.setdefault("validation_references", res.pop("references"))
        res.pop("references", None)
        s = score(res)
        for key in ("improvement_vs_madrc", "force_rms_ratio_vs_madrc", "return_agent_mean",
                    "J_agent_mean"):
            self.logger.record(f"eval/{key}", res[key])
        self.logger.record("eval/score", s)
        self.logger.dump(step)  # TensorBoard at the step printed below
        best = s < self.state.get("best_score", float("inf"))
        self.log(f"[eval] step {step}: J {res['J_agent_mean']:.4f} (MADRC "
                 f"{res['J_madrc_mean']:.4f}, {100 * res['improvement_vs_madrc']:+.1f} %), "
                 f"force x{res['force_rms_ratio_vs_madrc']:.3f}, ptp ok "
                 f"{res['bump_ptp_not_worse']}, score {s:.4f}{' (best)' if best else ''}")
        if best:
            self.state["best_score"] = s
            agent.save(self.out / "best", steps=step, validation=res, validation_score=s)
        self.save_state()
        if self.on_eval is not None:
            self.on_eval({"step": step, "score": s, "best_score": self.state["best_score"],
                          **{k: res[k] for k in EVAL_REPORT_KEYS}})
