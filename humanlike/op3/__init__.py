"""OP3 object manipulation from demonstration (SPEC.md section 2).

Layers, each one module: :mod:`~humanlike.op3.paper` (the paper's numbers),
:mod:`~humanlike.op3.robot` (URDF model), :mod:`~humanlike.op3.scene` (table and the five
objects), :mod:`~humanlike.op3.render` (headless numpy ray caster of the head camera),
:mod:`~humanlike.op3.teleop` (scripted keyboard operator), :mod:`~humanlike.op3.dataset` (npz
format, loader), :mod:`~humanlike.op3.augment`, :mod:`~humanlike.op3.models` (Models 1-6),
:mod:`~humanlike.op3.train` (training), :mod:`~humanlike.op3.report` (report.md and plots from
results.json), :mod:`~humanlike.op3.closed_loop`.

Torch is imported by :mod:`~humanlike.op3.augment`, :mod:`~humanlike.op3.models`,
:mod:`~humanlike.op3.train` and :mod:`~humanlike.op3.closed_loop` only; the other modules, and
this package, load without it (tested).
"""

from humanlike.op3.robot import Op3Robot, load_op3

__all__ = ["Op3Robot", "load_op3"]
