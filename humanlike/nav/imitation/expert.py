"""The expert of the imitation runs: the human-like operator of :mod:`humanlike.nav.operator`
steering along the task's route, with a speed law of ours for the linear acceleration.

* **Angular velocity**: :class:`~humanlike.nav.operator.HumanOperator` (reaction delay,
  smoothing, over-steer, hesitation, tremor; its look-around keeps it off walls and furniture),
  given the episode's route (:class:`~.tasks.EpisodeSpec`) and restarted at every episode
  (seeded by the episode's seed). With ``human=False`` its noise-free intent is used instead.
* **Linear acceleration** (the operator drives at constant speed, the paper's car did not):
  ``a = k (v_ref - v)`` clipped to ``+-a_max``, with the reference speed
  ``v_ref = v_cruise * clip(L / 1.5 m, 0.3, 1) * (1 - 0.5 |w| / w_full)``, slower where the
  straight way ahead is free for only ``L`` metres (the operator's arc check) and in turns.

The expert reads the environment's state (pose, speed, world, route): it is the person who sees
the robot and knows the floor plan, as in the paper. Its calls advance the operator's state
(delay line, route progress), so it is called once per step by the collection rules that need
it. Where it labels a state it does not drive (DAgger's policy steps, HG-DAgger's judgement),
the collection uses :meth:`NavExpert.label`, the operator's noise-free intent (the query the
operator's documentation names for DAgger-style labelling): its stick would otherwise answer
with its delay line and hesitations from states it did not see.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError
from humanlike.nav.collision import arc_free_length
from humanlike.nav.imitation.protocol import ImitationEnv
from humanlike.nav.imitation.tasks import TaskEnv
from humanlike.nav.operator import HumanOperator, OperatorConfig

__all__ = ["NavExpert"]


class NavExpert:
    """The route-following human-like operator with a speed law (module docstring).

    Args:
        human: Use the operator's human-like stick (True) or its noise-free intent (False).
        v_cruise: Cruise speed [m/s].
        gain: Speed-law gain [1/s].
    """

    def __init__(self, human: bool = True, v_cruise: float = 0.35, gain: float = 2.0) -> None:
        self.human = bool(human)
        self.v_cruise = float(v_cruise)
        self.gain = float(gain)
        self._episode: tuple[int, int] | None = None
        self._op: HumanOperator | None = None

    def _operator(self, env: TaskEnv) -> HumanOperator:
        key = (id(env), env.episode_id)
        if self._op is None or self._episode != key:
            assert env.spec is not None
            self._op = HumanOperator(
                env.current_world,
                base=env.base,
                route=list(env.spec.route),
                config=OperatorConfig(human=self.human),
                seed=env.episode_seed,
                dt=env.dt,
            )
            self._op.reset(env.pose())
            self._episode = key
        return self._op

    def __call__(self, env: ImitationEnv) -> NDArray[np.float64]:
        """The action ``(a [m/s^2], w [rad/s])`` when the expert drives ``env`` (human-like).

        Raises:
            InvalidInputError: ``env`` is not a :class:`~.tasks.TaskEnv` (the expert reads its
                world and route).
        """
        return self._action(env, self.human)

    def label(self, env: ImitationEnv) -> NDArray[np.float64]:
        """What the expert wants in the current state of ``env``: the operator's noise-free
        intent (no delay, hesitation or tremor) with the speed law; for states it labels
        without driving them (DAgger, HG-DAgger's judgement).
        """
        return self._action(env, False)

    def _action(self, env: ImitationEnv, human: bool) -> NDArray[np.float64]:
        if not isinstance(env, TaskEnv):
            raise InvalidInputError(
                f"expected the expert to drive a TaskEnv, got {type(env).__name__}"
            )
        op = self._operator(env)
        pose = env.pose()
        w = op.act(pose).omega if human else op.intent(pose)
        b = env.base
        free, _ = arc_free_length(
            env.current_world.obstacles,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            max(env.speed, 0.1),
            0.0,
            1.5 / max(env.speed, 0.1),
            0.05,
            b.radius,
            b.height,
        )
        w_full = op.config.omega_full
        v_ref = (
            self.v_cruise
            * float(np.clip(free / 1.5, 0.3, 1.0))
            * (1.0 - 0.5 * min(abs(w) / w_full, 1.0))
        )
        a = float(np.clip(self.gain * (v_ref - env.speed), -env.a_max, env.a_max))
        return np.array([a, float(w)])
