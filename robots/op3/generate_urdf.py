"""Write op3.urdf from the numbers of SPEC.md section 4 (see README.md for the source of each).

Run from anywhere: ``python robots/op3/generate_urdf.py``. The URDF is committed; this script is
the derivation, kept so that every number can be traced and replaced in one place. The URDF text
is our own (primitive geometry only); the kinematic numbers come from ROBOTIS's Apache-2.0
``op3_description`` / ``op3_kinematics_dynamics`` as transcribed in SPEC.md.
"""

from __future__ import annotations

import math
from pathlib import Path

PI = math.pi

# name: (parent link, child link, origin xyz [m], origin rpy [rad], axis, (lower, upper) [rad])
JOINTS = {
    "r_sho_pitch": (
        "body",
        "r_sho_pitch_link",
        (-0.001, -0.060, 0.111),
        (0, 0, 0),
        (0, -1, 0),
        (-0.5 * PI, 0.5 * PI),
    ),
    "r_sho_roll": (
        "r_sho_pitch_link",
        "r_sho_roll_link",
        (0.019, -0.0285, -0.010),
        (0, 0, 0),
        (-1, 0, 0),
        (-0.5 * PI, 0.3 * PI),
    ),
    "r_el": (
        "r_sho_roll_link",
        "r_el_link",
        (0.0, -0.0904, -0.0001),
        (0, 0, 0),
        (1, 0, 0),
        (-0.5 * PI, 0.5 * PI),
    ),
    "l_sho_pitch": (
        "body",
        "l_sho_pitch_link",
        (-0.001, 0.060, 0.111),
        (0, 0, 0),
        (0, 1, 0),
        (-0.5 * PI, 0.5 * PI),
    ),
    "l_sho_roll": (
        "l_sho_pitch_link",
        "l_sho_roll_link",
        (0.019, 0.0285, -0.010),
        (0, 0, 0),
        (-1, 0, 0),
        (-0.3 * PI, 0.5 * PI),
    ),
    "l_el": (
        "l_sho_roll_link",
        "l_el_link",
        (0.0, 0.0904, -0.0001),
        (0, 0, 0),
        (1, 0, 0),
        (-0.5 * PI, 0.5 * PI),
    ),
    "head_pan": (
        "body",
        "head_pan_link",
        (-0.001, 0.0, 0.1365),
        (0, 0, 0),
        (0, 0, 1),
        (-0.5 * PI, 0.5 * PI),
    ),
    "head_tilt": (
        "head_pan_link",
        "head_tilt_link",
        (0.010, 0.019, 0.0285),
        (0, 0, 0),
        (0, -1, 0),
        (-0.5 * PI, 0.5 * PI),
    ),
}
# Fixed frames: name: (parent link, child link, xyz [m], rpy [rad])
FIXED = {
    "r_hand_joint": ("r_el_link", "r_hand", (0.0, -0.15, 0.0), (0, 0, 0)),
    "l_hand_joint": ("l_el_link", "l_hand", (0.0, 0.15, 0.0), (0, 0, 0)),
    "cam_joint": (
        "head_tilt_link",
        "cam_optical",
        (0.01425, -0.019, 0.04975),
        (-0.5 * PI, 0.0, -0.5 * PI),
    ),
}
# Link masses [kg] (SPEC.md section 4, from op3_description).
MASS = {
    "body": 1.34928,
    "sho_pitch": 0.01176,
    "sho_roll": 0.17758,
    "el": 0.04127,
    "head_pan": 0.01176,
    "head_tilt": 0.13631,
}
# Actuator limits: NOT in SPEC.md; plausible values for a Dynamixel XM430-W350 (stall torque
# about 4.1 N m, no-load speed about 46 rpm = 4.8 rad/s at 12 V). Replace here if identified.
EFFORT_NM = 4.1
VELOCITY_RAD_S = 4.8
# Primitive geometry [m] (ours; chosen to look like the robot, used for rendering and inertia).
UPPER_ARM_RADIUS = 0.018
FOREARM_RADIUS = 0.015
HAND_RADIUS = 0.02
BODY_BOX = ((-0.01, 0.0, 0.045), (0.09, 0.10, 0.13))  # centre, size
HEAD_BOX = ((0.005, 0.0, 0.035), (0.08, 0.09, 0.075))  # in head_tilt_link (shifted by -0.019 y)


def box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    """Principal inertias [kg m^2] of a solid box about its centre of mass."""
    return (
        m * (sy * sy + sz * sz) / 12,
        m * (sx * sx + sz * sz) / 12,
        m * (sx * sx + sy * sy) / 12,
    )


def cyl_y_inertia(m: float, r: float, h: float) -> tuple[float, float, float]:
    """Principal inertias [kg m^2] of a solid cylinder along y about its centre of mass."""
    side = m * (3 * r * r + h * h) / 12
    return side, 0.5 * m * r * r, side


def fmt(v) -> str:
    """Space-separated numbers for a URDF attribute."""
    return " ".join(f"{x:.10g}" for x in v)


def inertial(m: float, com, inertia) -> str:
    """URDF <inertial> of mass m [kg] at com [m]."""
    ixx, iyy, izz = inertia
    return (
        f'    <inertial>\n      <origin xyz="{fmt(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{m}"/>\n'
        f'      <inertia ixx="{ixx:.6e}" ixy="0" ixz="0" iyy="{iyy:.6e}" iyz="0" '
        f'izz="{izz:.6e}"/>\n    </inertial>\n'
    )


def visual(geom: str, xyz, rpy=(0, 0, 0), material: str = "op3_grey") -> str:
    """URDF <visual> of one primitive."""
    return (
        f'    <visual>\n      <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
        f"      <geometry>{geom}</geometry>\n"
        f'      <material name="{material}"/>\n    </visual>\n'
    )


def links() -> str:
    """All <link> elements."""
    out = []
    (c, s) = BODY_BOX
    out.append(
        '  <link name="body">\n'
        + inertial(MASS["body"], c, box_inertia(MASS["body"], *s))
        + visual(f'<box size="{fmt(s)}"/>', c, material="op3_dark")
        + "  </link>\n"
    )
    for side, sgn in (("r", -1.0), ("l", 1.0)):
        out.append(
            f'  <link name="{side}_sho_pitch_link">\n'
            + inertial(MASS["sho_pitch"], (0, 0, 0), (1e-6, 1e-6, 1e-6))
            + visual(f'<sphere radius="{UPPER_ARM_RADIUS * 1.2:.4g}"/>', (0, 0, 0))
            + "  </link>\n"
        )
        h = 0.0904
        out.append(
            f'  <link name="{side}_sho_roll_link">\n'
            + inertial(
                MASS["sho_roll"],
                (0, sgn * h / 2, 0),
                cyl_y_inertia(MASS["sho_roll"], UPPER_ARM_RADIUS, h),
            )
            + visual(
                f'<cylinder radius="{UPPER_ARM_RADIUS}" length="{h}"/>',
                (0, sgn * h / 2, 0),
                (0.5 * PI, 0, 0),
            )
            + visual(f'<sphere radius="{UPPER_ARM_RADIUS * 1.1:.4g}"/>', (0, 0, 0))
            + "  </link>\n"
        )
        h = 0.15
        out.append(
            f'  <link name="{side}_el_link">\n'
            + inertial(
                MASS["el"], (0, sgn * h / 2, 0), cyl_y_inertia(MASS["el"], FOREARM_RADIUS, h)
            )
            + visual(
                f'<cylinder radius="{FOREARM_RADIUS}" length="{h}"/>',
                (0, sgn * h / 2, 0),
                (0.5 * PI, 0, 0),
            )
            + visual(f'<sphere radius="{UPPER_ARM_RADIUS}"/>', (0, 0, 0))
            + "  </link>\n"
        )
        out.append(
            f'  <link name="{side}_hand">\n'
            + visual(f'<sphere radius="{HAND_RADIUS}"/>', (0, 0, 0), material="op3_light")
            + "  </link>\n"
        )
    out.append(
        '  <link name="head_pan_link">\n'
        + inertial(MASS["head_pan"], (0, 0, 0), (1e-6, 1e-6, 1e-6))
        + "  </link>\n"
    )
    (c, s) = HEAD_BOX
    c_local = (c[0], -0.019, c[2])
    out.append(
        '  <link name="head_tilt_link">\n'
        + inertial(MASS["head_tilt"], c_local, box_inertia(MASS["head_tilt"], *s))
        + visual(f'<box size="{fmt(s)}"/>', c_local, material="op3_dark")
        + "  </link>\n"
    )
    out.append('  <link name="cam_optical"/>\n')
    return "".join(out)


def joints() -> str:
    """All <joint> elements."""
    out = []
    for name, (parent, child, xyz, rpy, axis, (lo, hi)) in JOINTS.items():
        out.append(
            f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
            f'    <axis xyz="{fmt(axis)}"/>\n'
            f'    <limit lower="{lo:.6f}" upper="{hi:.6f}" effort="{EFFORT_NM}" '
            f'velocity="{VELOCITY_RAD_S}"/>\n  </joint>\n'
        )
    for name, (parent, child, xyz, rpy) in FIXED.items():
        out.append(
            f'  <joint name="{name}" type="fixed">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n  </joint>\n'
        )
    return "".join(out)


def main() -> None:
    """Write op3.urdf next to this script."""
    text = (
        '<?xml version="1.0"?>\n'
        "<!-- OP3-like upper body for humanlike. Written by the humanlike developers "
        "(BSD-3-Clause, see LICENSE)\n     by robots/op3/generate_urdf.py from the numbers of "
        "ROBOTIS op3_description (Apache-2.0);\n     primitive geometry, see README.md. -->\n"
        '<robot name="op3">\n'
        '  <material name="op3_grey"><color rgba="0.55 0.55 0.58 1"/></material>\n'
        '  <material name="op3_dark"><color rgba="0.25 0.25 0.28 1"/></material>\n'
        '  <material name="op3_light"><color rgba="0.85 0.85 0.85 1"/></material>\n'
        + links()
        + joints()
        + "</robot>\n"
    )
    path = Path(__file__).resolve().parent / "op3.urdf"
    path.write_text(text)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
