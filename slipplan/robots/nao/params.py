# ruff: noqa: E501  (wide tables: one joint or link per line, columns aligned)
"""Documented parameters of the NAO H25 V5.0 humanoid, as readable tables.

Everything the URDF in this folder contains comes from these tables, through
:mod:`slipplan.robots.nao.generate`. Sources:

* **Link lengths** (:data:`LINKS_MM`): Aldebaran/SoftBank Robotics documentation, "NAO H25 -
  Links" (V3.3 and later, unchanged in V4/V5). Units: mm, as documented.
* **Joint ranges** (:data:`JOINTS`, degrees): Aldebaran documentation, "H25 - Joints" (V5 & V4).
* **Axes**: the documentation's sign convention (roll about x, pitch about y, yaw about z, all
  joint frames aligned at the zero pose); the two HipYawPitch axes are inclined at 45 degrees in
  the y-z plane (left: (0, 1, -1)/sqrt(2), right: (0, 1, 1)/sqrt(2)).
* **Velocity and effort limits, masses, centres of mass and inertia tensors** (:data:`JOINTS`,
  :data:`LINK_INERTIALS`): Aldebaran's "H25 - Masses" data as published in the BSD-licensed
  ``nao_description`` package of ros-naoqi/nao_robot (``naoV50_generated_urdf/nao.urdf``), whose
  numbers these tables reproduce; its licence is kept in :data:`REFERENCE_LICENSE` and in the
  header of the generated URDF.

Deliberate differences from that ROS description, each documented where it matters:

* ``FootHeight`` is the documented 45.19 mm (the ROS file uses 45.11 mm, the V3.2 value).
* ``HandOffsetZ`` is the documented 12.31 mm on both hands (the ROS file has 12.13 mm on the
  right hand).
* ``RKneePitch`` uses the documented right-knee range -5.90 to 121.47 degrees (the ROS file
  repeats the left knee's -5.29 to 121.04 degrees).
* The finger and sensor frames (and their 2 mg placeholder masses) are left out; the hands keep
  one ``LHand``/``RHand`` joint each.

``LHipYawPitch`` and ``RHipYawPitch`` are driven by **one motor** on the real robot (NAOqi
reports the same value for both). The model keeps both as independent revolute joints, as the
URDF format has no coupled joint that every parser honours; the inverse kinematics enforces
``LHipYawPitch == RHipYawPitch`` as a constraint, and verification reads both values.

``LHand``/``RHand`` are, in NAOqi, an opening fraction in [0, 1] (0 closed, 1 open), not an
angle; the model maps them to a rotation of the massless gripper frame so that the joint exists
with the NAOqi name and range. They carry no mass and do not affect the COM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Documented link lengths (mm), NAO H25 V5 ("Links" page, main lengths).
LINKS_MM: dict[str, float] = {
    "NeckOffsetZ": 126.50,
    "ShoulderOffsetY": 98.00,
    "ShoulderOffsetZ": 100.00,
    "UpperArmLength": 105.00,
    "ElbowOffsetY": 15.00,
    "LowerArmLength": 55.95,
    "HandOffsetX": 57.75,
    "HandOffsetZ": 12.31,
    "HipOffsetY": 50.00,
    "HipOffsetZ": 85.00,
    "ThighLength": 100.00,
    "TibiaLength": 102.90,
    "FootHeight": 45.19,
}


def link_m(name: str) -> float:
    """A documented link length in metres (``LINKS_MM[name] / 1000``)."""
    return LINKS_MM[name] / 1000.0


_S = math.sqrt(0.5)
X = (1.0, 0.0, 0.0)
Y = (0.0, 1.0, 0.0)
Z = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint of the model.

    Attributes:
        name: NAOqi joint name.
        parent: Parent link.
        child: Child link.
        offset_mm: Position of the joint in the parent link frame (mm); entries are documented
            link lengths (signed).
        axis: Unit rotation axis in the joint frame.
        lower_deg: Lower position limit (degrees, as documented).
        upper_deg: Upper position limit (degrees).
        velocity_radps: Velocity limit (rad/s).
        effort_nm: Effort limit (N m).
        angle_unit: ``"deg"`` for real angles; ``"fraction"`` for the NAOqi hand opening in
            [0, 1], whose limits are given as the raw fraction (not converted to radians).
    """

    name: str
    parent: str
    child: str
    offset_mm: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower_deg: float
    upper_deg: float
    velocity_radps: float
    effort_nm: float
    angle_unit: str = "deg"

    @property
    def lower_rad(self) -> float:
        """Lower limit in the model's unit (rad, or the raw fraction for the hands)."""
        return self.lower_deg if self.angle_unit == "fraction" else math.radians(self.lower_deg)

    @property
    def upper_rad(self) -> float:
        """Upper limit in the model's unit (rad, or the raw fraction for the hands)."""
        return self.upper_deg if self.angle_unit == "fraction" else math.radians(self.upper_deg)


L = LINKS_MM
# fmt: off
#: Every joint, in NAOqi's "Body" order. offset_mm uses the documented lengths above.
JOINTS: tuple[JointSpec, ...] = (
    # name            parent        child         offset_mm (x, y, z)                          axis  lower    upper   vel rad/s  effort N m
    JointSpec("HeadYaw",        "torso",     "Neck",      (0, 0, L["NeckOffsetZ"]),                     Z, -119.5, 119.5, 8.26797, 1.547),
    JointSpec("HeadPitch",      "Neck",      "Head",      (0, 0, 0),                                    Y, -38.5, 29.5, 7.19407, 1.532),
    JointSpec("LShoulderPitch", "torso",     "LShoulder", (0, L["ShoulderOffsetY"], L["ShoulderOffsetZ"]), Y, -119.5, 119.5, 8.26797, 1.329),
    JointSpec("LShoulderRoll",  "LShoulder", "LBicep",    (0, 0, 0),                                    Z, -18.0, 76.0, 7.19407, 1.7835),
    JointSpec("LElbowYaw",      "LBicep",    "LElbow",    (L["UpperArmLength"], L["ElbowOffsetY"], 0),  X, -119.5, 119.5, 8.26797, 1.547),
    JointSpec("LElbowRoll",     "LElbow",    "LForeArm",  (0, 0, 0),                                    Z, -88.5, -2.0, 7.19407, 1.532),
    JointSpec("LWristYaw",      "LForeArm",  "l_wrist",   (L["LowerArmLength"], 0, 0),                  X, -104.5, 104.5, 24.6229, 0.4075),
    JointSpec("LHand",          "l_wrist",   "l_gripper", (L["HandOffsetX"], 0, -L["HandOffsetZ"]),     X, 0.0, 1.0, 8.33, 0.292, "fraction"),
    JointSpec("LHipYawPitch",   "torso",     "LPelvis",   (0, L["HipOffsetY"], -L["HipOffsetZ"]),       (0.0, _S, -_S), -65.62, 42.44, 4.16174, 3.348),
    JointSpec("LHipRoll",       "LPelvis",   "LHip",      (0, 0, 0),                                    X, -21.74, 45.29, 4.16174, 3.348),
    JointSpec("LHipPitch",      "LHip",      "LThigh",    (0, 0, 0),                                    Y, -88.00, 27.73, 6.40239, 3.023),
    JointSpec("LKneePitch",     "LThigh",    "LTibia",    (0, 0, -L["ThighLength"]),                    Y, -5.29, 121.04, 6.40239, 3.023),
    JointSpec("LAnklePitch",    "LTibia",    "LAnklePitch", (0, 0, -L["TibiaLength"]),                  Y, -68.15, 52.86, 6.40239, 3.023),
    JointSpec("LAnkleRoll",     "LAnklePitch", "l_ankle", (0, 0, 0),                                    X, -22.79, 44.06, 4.16174, 3.348),
    JointSpec("RHipYawPitch",   "torso",     "RPelvis",   (0, -L["HipOffsetY"], -L["HipOffsetZ"]),      (0.0, _S, _S), -65.62, 42.44, 4.16174, 3.348),
    JointSpec("RHipRoll",       "RPelvis",   "RHip",      (0, 0, 0),                                    X, -45.29, 21.74, 4.16174, 3.348),
    JointSpec("RHipPitch",      "RHip",      "RThigh",    (0, 0, 0),                                    Y, -88.00, 27.73, 6.40239, 3.0226),
    JointSpec("RKneePitch",     "RThigh",    "RTibia",    (0, 0, -L["ThighLength"]),                    Y, -5.90, 121.47, 6.40239, 3.0226),
    JointSpec("RAnklePitch",    "RTibia",    "RAnklePitch", (0, 0, -L["TibiaLength"]),                  Y, -67.97, 53.40, 6.40239, 3.0226),
    JointSpec("RAnkleRoll",     "RAnklePitch", "r_ankle", (0, 0, 0),                                    X, -44.06, 22.79, 4.16174, 3.348),
    JointSpec("RShoulderPitch", "torso",     "RShoulder", (0, -L["ShoulderOffsetY"], L["ShoulderOffsetZ"]), Y, -119.5, 119.5, 8.26797, 1.329),
    JointSpec("RShoulderRoll",  "RShoulder", "RBicep",    (0, 0, 0),                                    Z, -76.0, 18.0, 7.19407, 1.783),
    JointSpec("RElbowYaw",      "RBicep",    "RElbow",    (L["UpperArmLength"], -L["ElbowOffsetY"], 0), X, -119.5, 119.5, 8.26797, 1.547),
    JointSpec("RElbowRoll",     "RElbow",    "RForeArm",  (0, 0, 0),                                    Z, 2.0, 88.5, 7.19407, 1.532),
    JointSpec("RWristYaw",      "RForeArm",  "r_wrist",   (L["LowerArmLength"], 0, 0),                  X, -104.5, 104.5, 24.6229, 0.4075),
    JointSpec("RHand",          "r_wrist",   "r_gripper", (L["HandOffsetX"], 0, -L["HandOffsetZ"]),     X, 0.0, 1.0, 8.33, 0.292, "fraction"),
)

#: Link inertials: mass (kg), centre of mass in the link frame (m), inertia tensor about the
#: COM in the link frame (ixx, ixy, ixz, iyy, iyz, izz), kg m^2. Aldebaran "H25 - Masses" (V5).
LINK_INERTIALS: dict[str, tuple[float, tuple[float, float, float], tuple[float, ...]]] = {
    "torso":       (1.04956, (-0.00413, 0.0, 0.04342),      (0.00308361, 1.43116e-05, -3.30211e-05, 0.0028835, -2.70793e-05, 0.0015924)),
    "Neck":        (0.07842, (-1e-05, 0.0, -0.02742),       (1.60324e-05, 1.57e-09, 3.16276e-09, 1.70394e-05, -5.295e-08, 5.53372e-06)),
    "Head":        (0.60533, (-0.00112, 0.0, 0.05258),      (0.000957766, 8.78814e-06, 5.33702e-06, 0.000816836, -2.99579e-05, 0.000984976)),
    "LShoulder":   (0.09304, (-0.00165, -0.02663, 0.00014), (1.83025e-05, 2.06011e-06, 1.88776e-09, 1.39005e-05, -3.66592e-07, 2.01862e-05)),
    "LBicep":      (0.15777, (0.02455, 0.00563, 0.0033),    (8.7181e-05, -2.53381e-05, -1.4213e-05, 0.000274712, 4.71439e-07, 0.000241812)),
    "LElbow":      (0.06483, (-0.02744, 0.0, -0.00014),     (5.59588e-06, 4.21e-09, 2.92241e-07, 2.66179e-05, -1.84e-09, 2.76294e-05)),
    "LForeArm":    (0.07761, (0.02556, 0.00281, 0.00076),   (2.46746e-05, 3.23152e-06, 1.58221e-06, 3.83837e-05, 1.39194e-07, 3.59708e-05)),
    "l_wrist":     (0.18533, (0.03434, -0.00088, 0.00308),  (6.86477e-05, 1.15465e-07, -2.87254e-06, 0.000135756, 2.67539e-06, 0.000133228)),
    "LPelvis":     (0.06981, (-0.00781, -0.01114, 0.02661), (2.3407e-05, 1.07922e-06, -1.76003e-06, 4.76355e-05, 2.76058e-06, 4.97021e-05)),
    "LHip":        (0.14053, (-0.01549, 0.00029, -0.00515), (2.38445e-05, -6.53605e-07, 7.12893e-06, 6.08246e-05, -2.14072e-07, 5.43691e-05)),
    "LThigh":      (0.38968, (0.00138, 0.00221, -0.05373),  (0.000509844, 2.11296e-06, 5.64129e-05, 0.000465358, -7.91029e-06, 0.000301098)),
    "LTibia":      (0.30142, (0.00453, 0.00225, -0.04936),  (0.000446171, 3.70584e-06, -3.09008e-05, 0.000388084, 6.01953e-06, 0.000185516)),
    "LAnklePitch": (0.13416, (0.00045, 0.00029, 0.00685),   (3.22034e-05, -8.83212e-09, 4.27549e-06, 6.7943e-05, 2.84849e-07, 5.48269e-05)),
    "l_ankle":     (0.17184, (0.02542, 0.0033, -0.03239),   (8.72911e-05, 8.71925e-06, -2.10563e-06, 0.000353024, 3.73459e-07, 0.000412846)),
    "RPelvis":     (0.06981, (-0.00781, 0.01114, 0.02661),  (3.18766e-05, -1.07152e-06, -1.77295e-06, 5.18361e-05, -7.00664e-06, 5.39657e-05)),
    "RHip":        (0.14053, (-0.01549, -0.00029, -0.00515), (2.38475e-05, 6.12085e-07, 7.10235e-06, 6.0824e-05, 2.12392e-07, 5.43727e-05)),
    "RThigh":      (0.38968, (0.00138, -0.00221, -0.05373), (0.000510607, -2.02799e-06, 5.69893e-05, 0.0004665, 7.09563e-06, 0.000301333)),
    "RTibia":      (0.30142, (0.00453, -0.00225, -0.04936), (0.000446921, -3.96872e-06, -3.94009e-05, 0.000387711, -5.00034e-06, 0.000183741)),
    "RAnklePitch": (0.13416, (0.00045, -0.00029, 0.00685),  (3.22017e-05, 4.68321e-08, 4.28821e-06, 6.79885e-05, -2.71089e-07, 5.48747e-05)),
    "r_ankle":     (0.17184, (0.02542, -0.0033, -0.03239),  (8.71513e-05, -8.53992e-06, -2.35184e-06, 0.000352156, -4.81708e-07, 0.000412125)),
    "RShoulder":   (0.09304, (-0.00165, 0.02663, 0.00014),  (1.83025e-05, -2.06011e-06, 1.88776e-09, 1.39005e-05, 3.66592e-07, 2.01862e-05)),
    "RBicep":      (0.15777, (0.02455, -0.00563, 0.0033),   (0.000103401, 5.48849e-05, -1.32643e-05, 0.00027077, 9.16707e-06, 0.000254529)),
    "RElbow":      (0.06483, (-0.02744, 0.0, -0.00014),     (5.59588e-06, 4.21e-09, 2.92241e-07, 2.66179e-05, -1.84e-09, 2.76294e-05)),
    "RForeArm":    (0.07761, (0.02556, -0.00281, 0.00076),  (2.47331e-05, -3.2418e-06, 9.06451e-07, 3.84719e-05, -1.38804e-07, 3.59319e-05)),
    "r_wrist":     (0.18533, (0.03434, 0.00088, 0.00308),   (6.86477e-05, 1.13165e-05, -2.87254e-06, 0.000135756, 3.68003e-06, 0.000133228)),
}
# fmt: on

#: Links without a documented mass (the gripper frames moved by LHand/RHand): massless.
MASSLESS_LINKS: tuple[str, ...] = ("l_gripper", "r_gripper")

#: Top camera position from HeadPitch (mm), Aldebaran "H25 - Video camera" (V5); its 1.2 degree
#: downward tilt is not modelled (the frame only serves placo's head-distance measurement).
CAMERA_TOP_MM = (58.71, 0.0, 63.64)

#: Fixed frames: name -> (parent link, offset in the parent frame in m). The soles are
#: FootHeight below the ankle (foot bottom, under the ankle axes); trunk/left_foot/right_foot
#: are aliases of torso/l_sole/r_sole and left_hip_yaw/right_hip_yaw/head_base/head_pitch/
#: camera the frames placo's HumanoidRobot measures (leg spacing, head geometry).
FIXED_FRAMES: tuple[tuple[str, str, tuple[float, ...]], ...] = (
    ("l_sole", "l_ankle", (0.0, 0.0, -link_m("FootHeight"))),
    ("r_sole", "r_ankle", (0.0, 0.0, -link_m("FootHeight"))),
    ("trunk", "torso", (0.0, 0.0, 0.0)),
    ("left_foot", "l_sole", (0.0, 0.0, 0.0)),
    ("right_foot", "r_sole", (0.0, 0.0, 0.0)),
    ("left_hip_yaw", "LPelvis", (0.0, 0.0, 0.0)),
    ("right_hip_yaw", "RPelvis", (0.0, 0.0, 0.0)),
    ("head_base", "Neck", (0.0, 0.0, 0.0)),
    ("head_pitch", "Head", (0.0, 0.0, 0.0)),
    ("camera", "Head", tuple(v / 1000.0 for v in CAMERA_TOP_MM)),
)

#: Sole collision box (m): NAO's foot outline is about 160 mm x 88 mm. Its centre is placed at
#: the centre of the documented force-sensor (FSR) layout - FSRs at x = +70.25 / -30.25 mm and
#: y = +29.9 / -23.1 mm (left foot; mirrored on the right) from the ankle - i.e. 20 mm ahead
#: of the ankle and 3.4 mm outwards. The box's bottom face lies in the sole plane.
SOLE_LENGTH_M = 0.160
SOLE_WIDTH_M = 0.088
SOLE_THICKNESS_M = 0.010
SOLE_CENTRE_X_M = 0.020
SOLE_CENTRE_Y_OUT_M = 0.0034

#: NAOqi "Body" joint order (26 names: 25 motors, HipYawPitch counted on both sides).
NAOQI_JOINT_NAMES: tuple[str, ...] = tuple(j.name for j in JOINTS)

#: Joints of each leg, hip to ankle.
LEFT_LEG = ("LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll")
RIGHT_LEG = ("RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll")

REFERENCE_LICENSE = """\
Copyright (c) 2009-2013, A. Hornung, University of Freiburg
All rights reserved.

Redistribution and use in source and binary forms, with or without
modification, are permitted provided that the following conditions are met:

    * Redistributions of source code must retain the above copyright
      notice, this list of conditions and the following disclaimer.
    * Redistributions in binary form must reproduce the above copyright
      notice, this list of conditions and the following disclaimer in the
      documentation and/or other materials provided with the distribution.
    * Neither the name of the University of Freiburg nor the names of its
      contributors may be used to endorse or promote products derived from
      this software without specific prior written permission.

THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"
AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE
IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE
ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT OWNER OR CONTRIBUTORS BE
LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR
CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF
SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS
INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN
CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE)
ARISING IN ANY WAY OUT OF THE USE OF THIS SOFTWARE, EVEN IF ADVISED OF THE
POSSIBILITY OF SUCH DAMAGE.
"""
"""Licence of the ros-naoqi ``nao_description`` data the mass tables reproduce (BSD-3)."""
