"""OP3 object manipulation from demonstration (SPEC.md section 2).

Layers, each one module: :mod:`~humanlike.op3.robot` (URDF model), :mod:`~humanlike.op3.scene`
(table and the five objects), :mod:`~humanlike.op3.render` (headless numpy ray caster of the head
camera), :mod:`~humanlike.op3.teleop` (scripted keyboard operator), :mod:`~humanlike.op3.dataset`
(npz format, loader), :mod:`~humanlike.op3.augment`, :mod:`~humanlike.op3.models` (Models 1-6),
:mod:`~humanlike.op3.train` (training and report), :mod:`~humanlike.op3.closed_loop`.
Torch is imported only by the model, training and closed-loop modules.
"""

from humanlike.op3.robot import Op3Robot, load_op3

__all__ = ["Op3Robot", "load_op3"]
