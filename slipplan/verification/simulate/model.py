"""The MuJoCo model of a replay: the package's NAO URDF on the problem's floor.

Choices (each one deliberate; the README's "Physics ground truth" section gives the reasons):

* **Robot.** :func:`slipplan.robots.nao_urdf_path` compiled by MuJoCo's URDF importer, with a
  free joint on ``torso`` and ``LHand``/``RHand`` turned into fixed joints (hands locked; their
  fingers are massless in the URDF). Every joint gets ``armature_kgm2`` of reflected rotor
  inertia (the URDF has none; NAO's 17 mm motors behind 130-200:1 gears give about 1e-3 to
  4e-3 kg m^2) and a little viscous damping.
* **Servos.** One ``general`` actuator per joint (``LHipYawPitch`` and ``RHipYawPitch`` are one
  motor on NAO: with ``couple_hip_yaw_pitch`` an equality constraint ties the two joints and
  only the left actuator drives them, the right one passive, within one motor's effort):
  ``tau = kp (q_ref - q) + kd (qd_ref - qd)``,
  a PD with velocity feed-forward, written as ``gain * ctrl + bias`` with
  ``ctrl = q_ref + (kd / kp) qd_ref`` so that the damping term is integrated implicitly
  (``implicitfast``). With ``torque_limits`` the actuator force is clamped to the URDF effort;
  without, neither the actuator nor the joint is clamped (MuJoCo's URDF importer would cap the
  joint at its effort on its own).
* **Contacts.** Only the two 160 x 88 mm sole boxes touch anything: every geom has
  ``contype = conaffinity = 0`` and each sole meets each floor geom through an explicit
  ``<pair>`` (``condim`` 3, elliptic cone, ``impratio`` 100 so that friction is as stiff as the
  normal constraint and a sole below its friction limit does not creep). The pair's friction
  is the mu of the friction map under that sole, updated every control step
  (:meth:`SimModel.update_friction`): MuJoCo has one friction per geom, so a pair per sole is
  what lets the two feet stand on different patches of one floor.
* **Floor.** ``Flat`` and ``Plane``: a plane geom; ``Steps``: one box per tread, as a convex
  mesh (:func:`_box_mesh_geom`: the box-box collider loses contact points);
  ``HeightMap``: an ``hfield`` on the map's nodes.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

if TYPE_CHECKING:
    from mujoco import MjData

    from slipplan.terrain import Terrain
    from slipplan.verification.surface import FrictionLike

__all__ = ["SOLE_HALF_SIZE_M", "ContactSettings", "SimModel", "build_model"]

#: Half length and half width of a NAO sole box (m).
SOLE_HALF_SIZE_M = (0.08, 0.044)
#: NAO's two hip yaw-pitch joints, driven by one motor (the left servo drives, the right follows).
HIP_YAW_PITCH = ("LHipYawPitch", "RHipYawPitch")
#: Joints held fixed (NAO's hands: opening fractions, massless fingers in the URDF).
LOCKED_JOINTS = ("LHand", "RHand")
#: Floor friction that the robot's own geoms never override (they take part in no contact).
_SOLE_NAMES = ("l_sole", "r_sole")
#: Half extent of the plane geom drawn for a flat or sloped floor (m; the plane is infinite).
_PLANE_HALF_SIZE_M = 10.0


@dataclass(frozen=True)
class ContactSettings:
    """Simulation settings (the sensitivity study varies them).

    Attributes:
        timestep_s: Physics time step (s).
        kp_nm_per_rad: Servo stiffness (N m / rad).
        kd_nms_per_rad: Servo damping (N m s / rad).
        solref_timeconst_s: Contact time constant of ``solref`` (s; critically damped).
        armature_kgm2: Reflected rotor inertia added to every joint (kg m^2).
        joint_damping_nms: Viscous joint damping (N m s / rad).
        impratio: Ratio of frictional to normal constraint impedance.
        couple_hip_yaw_pitch: Tie ``RHipYawPitch`` to ``LHipYawPitch`` (NAO's one motor: an
            equality constraint, the left servo driving both) instead of two servos.
    """

    timestep_s: float = 1e-3
    kp_nm_per_rad: float = 1000.0
    kd_nms_per_rad: float = 10.0
    solref_timeconst_s: float = 0.005
    armature_kgm2: float = 2e-3
    joint_damping_nms: float = 0.01
    impratio: float = 100.0
    couple_hip_yaw_pitch: bool = False

    def __post_init__(self) -> None:
        limits = {
            "timestep_s": (1e-5, 1e-2),
            "kp_nm_per_rad": (1e-3, 1e5),
            "kd_nms_per_rad": (0.0, 1e3),
            "solref_timeconst_s": (1e-4, 1.0),
            "armature_kgm2": (0.0, 1.0),
            "joint_damping_nms": (0.0, 1e3),
            "impratio": (1.0, 1e4),
        }
        for name, (low, high) in limits.items():
            value = getattr(self, name)
            if not (
                isinstance(value, int | float) and math.isfinite(value) and low <= value <= high
            ):
                raise ParameterError(name, value, f"[{low:g}, {high:g}]")
        if not isinstance(self.couple_hip_yaw_pitch, bool):
            raise ParameterError("couple_hip_yaw_pitch", self.couple_hip_yaw_pitch, "True or False")
        if self.solref_timeconst_s < 2.0 * self.timestep_s:
            raise ParameterError(
                "solref_timeconst_s",
                self.solref_timeconst_s,
                f">= 2 timestep_s = {2 * self.timestep_s:g} s (MuJoCo's stability bound)",
            )


@dataclass
class SimModel:
    """A compiled replay model and the indices the replay needs.

    Attributes:
        model: ``mujoco.MjModel``.
        joint_names: NAOqi names of the actuated joints, in actuator order.
        qpos_adr: qpos address of each actuated joint.
        dof_adr: qvel address of each actuated joint.
        effort_nm: URDF effort limit of each actuated joint (N m).
        sole_body: Body id of ``l_sole``, ``r_sole``.
        sole_geom: Geom id of the left and right sole boxes.
        pair_ids: Per sole, the ids of its contact pairs (one per floor geom).
        friction: The friction map (anything with ``mu(x, y)``).
        variable_friction: Whether the map has patches (the pairs are updated per step).
        settings: The settings it was built with.
        driven: Per actuator, whether it is a servo (False: the passive twin of a coupled
            joint, moved by the equality constraint).
    """

    model: Any
    joint_names: tuple[str, ...]
    qpos_adr: NDArray
    dof_adr: NDArray
    effort_nm: NDArray
    sole_body: tuple[int, int]
    sole_geom: tuple[int, int]
    pair_ids: tuple[tuple[int, ...], tuple[int, ...]]
    friction: Any
    variable_friction: bool
    settings: ContactSettings
    driven: NDArray

    def set_servos(self, kp_nm_per_rad: float, kd_nms_per_rad: float) -> None:
        """Servo gains of every driven actuator."""
        m, on = self.model, self.driven
        m.actuator_gainprm[on, 0] = kp_nm_per_rad
        m.actuator_biasprm[on, 1] = -kp_nm_per_rad
        m.actuator_biasprm[on, 2] = -kd_nms_per_rad

    def sole_mu(self, data: MjData) -> tuple[float, float]:
        """mu of the friction map under each sole: the lowest at its centre and corners."""
        out = []
        hx, hy = SOLE_HALF_SIZE_M
        corners = np.array([[0, 0], [hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]], dtype=float)
        for geom in self.sole_geom:
            centre = data.geom_xpos[geom]
            rot = data.geom_xmat[geom].reshape(3, 3)
            pts = centre[None, :2] + corners @ rot[:2, :2].T
            out.append(float(np.min(self.friction.mu(pts[:, 0], pts[:, 1]))))
        return out[0], out[1]

    def update_friction(self, data: MjData) -> tuple[float, float]:
        """Set every pair's sliding friction to the mu under its sole; returns both mu."""
        mus = self.sole_mu(data)
        for pairs, mu in zip(self.pair_ids, mus, strict=True):
            for pid in pairs:
                self.model.pair_friction[pid, 0] = mu
                self.model.pair_friction[pid, 1] = mu
        return mus


def _robot_xml(urdf_text: str) -> str:
    """The URDF with the hands locked and MuJoCo's compiler options."""
    root = ET.fromstring(urdf_text)
    for joint in root.findall("joint"):
        if joint.get("name") in LOCKED_JOINTS:
            joint.set("type", "fixed")
            for child in list(joint):
                if child.tag in ("limit", "axis", "dynamics"):
                    joint.remove(child)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(
        ext, "compiler", discardvisual="true", fusestatic="false", inertiafromgeom="false"
    )
    return ET.tostring(root, encoding="unicode")


def _box_mesh_geom(spec: Any, mujoco: Any, name: str, half_m: tuple[float, ...]) -> Any:
    """A world geom ``name``: a box of half extents ``half_m`` (m) as a convex mesh.

    Not a ``box`` geom: MuJoCo's box-box collider drops to one contact point when a sole over a
    tread tilts by a milliradian (all four corners of the overlap 0.3-0.7 mm deep), so a sole
    standing on a stair rocks on a point; a sole box meets a mesh through the convex collider
    with multi-contact, which keeps every corner of the overlap.
    """
    hx, hy, hz = half_m
    mesh = spec.add_mesh(name=f"{name}_mesh")
    mesh.uservert = [
        c for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1) for c in (sx * hx, sy * hy, sz * hz)
    ]
    g = spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, name=name)
    g.meshname = mesh.name
    return g


def _floor(spec: Any, mujoco: Any, terrain: Any) -> list[Any]:
    """Add the terrain's geoms to the world body; returns them."""
    from slipplan.terrain import Flat, HeightMap, Plane, Steps

    world = spec.worldbody
    geoms = []
    if isinstance(terrain, Flat):
        g = world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, name="floor")
        g.size = [_PLANE_HALF_SIZE_M, _PLANE_HALF_SIZE_M, 0.1]
        g.pos = [0.0, 0.0, terrain.z_m]
        geoms.append(g)
    elif isinstance(terrain, Plane):
        g = world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, name="floor")
        g.size = [_PLANE_HALF_SIZE_M, _PLANE_HALF_SIZE_M, 0.1]
        g.pos = [0.0, 0.0, terrain.z0_m]
        # Rotate +z onto the uphill-tilted normal: about the horizontal axis normal to the
        # uphill direction, by the slope angle.
        d = terrain.direction_rad
        axis = np.array([math.sin(d), -math.cos(d), 0.0])
        half = 0.5 * terrain.slope_rad
        g.quat = [math.cos(half), *(math.sin(half) * axis)]
        geoms.append(g)
    elif isinstance(terrain, Steps):
        edges = np.asarray(terrain.edges_x_m, dtype=float)
        heights = np.asarray(terrain.heights_m, dtype=float)
        x_lo, x_hi, y_lo, y_hi = (float(v) for v in terrain.bounds())
        x_lo = min(x_lo, edges[0] - 5.0) if math.isfinite(x_lo) else edges[0] - 5.0
        x_hi = max(x_hi, edges[-1] + 5.0) if math.isfinite(x_hi) else edges[-1] + 5.0
        y_half = 5.0 if not (math.isfinite(y_lo) and math.isfinite(y_hi)) else 0.5 * (y_hi - y_lo)
        y_mid = 0.0 if not math.isfinite(y_lo + y_hi) else 0.5 * (y_lo + y_hi)
        bounds = [x_lo, *edges.tolist(), x_hi]
        bottom = float(heights.min()) - 0.5
        for i, z in enumerate(heights.tolist()):
            extent = (0.5 * (bounds[i + 1] - bounds[i]), y_half, 0.5 * (z - bottom))
            g = _box_mesh_geom(spec, mujoco, f"tread{i}", extent)
            g.pos = [0.5 * (bounds[i] + bounds[i + 1]), y_mid, 0.5 * (z + bottom)]
            geoms.append(g)
    elif isinstance(terrain, HeightMap):
        grid = np.asarray(terrain.grid_m, dtype=float)
        ny, nx = grid.shape
        z_lo, z_hi = float(grid.min()), float(grid.max())
        span = max(z_hi - z_lo, 1e-6)
        base = 0.1
        hf = spec.add_hfield(name="terrain")
        hf.nrow, hf.ncol = ny, nx
        res = terrain.resolution_m
        hf.size = [0.5 * res * (nx - 1), 0.5 * res * (ny - 1), span, base]
        hf.userdata = ((grid - z_lo) / span).ravel().tolist()
        g = world.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, name="floor", hfieldname="terrain")
        ox, oy = terrain.origin_m
        g.pos = [ox + 0.5 * res * (nx - 1), oy + 0.5 * res * (ny - 1), z_lo]
        geoms.append(g)
    else:
        raise ParameterError(
            "terrain", type(terrain).__name__, "Flat, Plane, Steps or HeightMap for a simulation"
        )
    return geoms


def build_model(
    terrain: Terrain,
    friction: FrictionLike,
    *,
    torque_limits: bool = False,
    settings: ContactSettings | None = None,
) -> SimModel:
    """Compile NAO on ``terrain`` with the friction of ``friction`` (see the module docstring).

    Args:
        terrain: A slipplan terrain (``Flat``, ``Plane``, ``Steps`` or ``HeightMap``).
        friction: Anything with vectorised ``mu(x, y)`` (a ``FrictionMap``).
        torque_limits: Clamp every servo and its joint to the URDF effort limit (False:
            neither; MuJoCo's URDF importer would otherwise cap each joint itself).
        settings: Time step, servo gains and contact softness (default :class:`ContactSettings`).

    Returns:
        A :class:`SimModel`.
    """
    import mujoco

    from slipplan.robots import nao_urdf_path

    settings = ContactSettings() if settings is None else settings
    urdf = nao_urdf_path().read_text(encoding="utf-8")
    spec = mujoco.MjSpec.from_string(_robot_xml(urdf))
    spec.option.timestep = settings.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = settings.impratio
    torso = spec.body("torso")
    torso.add_freejoint(name="base")
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    floors = _floor(spec, mujoco, terrain)
    for g in floors:
        g.contype = 0
        g.conaffinity = 0
        g.rgba = [0.6, 0.6, 0.55, 1.0]
    # Actuated joints: the URDF's revolute joints that NAOqi names, hands excluded.
    effort: dict[str, float] = {}
    root = ET.fromstring(urdf)
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "revolute" and limit is not None:
            effort[str(joint.get("name"))] = float(limit.get("effort", "nan"))
    names = tuple(n for n in NAOQI_JOINT_NAMES if n in effort and n not in LOCKED_JOINTS)
    coupled = settings.couple_hip_yaw_pitch and all(n in names for n in HIP_YAW_PITCH)
    if coupled:
        # NAO's hip yaw-pitch joints are one motor: RHipYawPitch = LHipYawPitch
        tie = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name="hip_yaw_pitch")
        tie.name1, tie.name2 = HIP_YAW_PITCH[1], HIP_YAW_PITCH[0]
        tie.data[0:5] = [0.0, 1.0, 0.0, 0.0, 0.0]
        tie.solref = [2.0 * settings.timestep_s, 1.0]  # as stiff as the integrator allows
    driven = np.array([not (coupled and n == HIP_YAW_PITCH[1]) for n in names])
    for name, drives in zip(names, driven, strict=True):
        j = spec.joint(name)
        j.armature = settings.armature_kgm2
        j.damping = [settings.joint_damping_nms, 0.0, 0.0]
        kp, kd = (settings.kp_nm_per_rad, settings.kd_nms_per_rad) if drives else (0.0, 0.0)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = kp
        act.biasprm[0:3] = [0.0, -kp, -kd]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        # MuJoCo's URDF importer caps every joint's actuator force at its URDF effort
        # (actfrclimited); the clamp is set here on both levels or on neither, so that
        # torque_limits=False replays ideal servos and not servos saturating unseen.
        limited = (
            mujoco.mjtLimited.mjLIMITED_TRUE if torque_limits else mujoco.mjtLimited.mjLIMITED_FALSE
        )
        j.actfrclimited = limited
        act.forcelimited = limited
        if torque_limits:
            j.actfrcrange = [-effort[name], effort[name]]
            act.forcerange = [-effort[name], effort[name]]
    # The sole boxes are the only geoms of the sole links.
    sole_geoms = []
    for sole in _SOLE_NAMES:
        body = spec.body(sole)
        boxes = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX]
        if len(boxes) != 1:
            raise ParameterError("robot URDF", sole, "one collision box per sole")
        boxes[0].name = f"{sole}_box"
        sole_geoms.append(boxes[0])
    mu0 = float(np.min(friction.mu(np.zeros(1), np.zeros(1))))
    for sole_geom in sole_geoms:
        for floor in floors:
            pair = spec.add_pair(
                name=f"{sole_geom.name}-{floor.name}",
                geomname1=sole_geom.name,
                geomname2=floor.name,
            )
            pair.condim = 3
            pair.friction = [mu0, mu0, 0.0, 0.0, 0.0]
            pair.solref = [settings.solref_timeconst_s, 1.0]
    model = spec.compile()
    qpos_adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in names])
    dof_adr = np.array([model.jnt_dofadr[model.joint(n).id] for n in names])
    pair_ids = tuple(tuple(model.pair(f"{s}_box-{f.name}").id for f in floors) for s in _SOLE_NAMES)
    patches = getattr(friction, "patches", ())
    return SimModel(
        model=model,
        joint_names=names,
        qpos_adr=qpos_adr,
        dof_adr=dof_adr,
        effort_nm=np.array([effort[n] for n in names]),
        sole_body=(model.body("l_sole").id, model.body("r_sole").id),
        sole_geom=(model.geom("l_sole_box").id, model.geom("r_sole_box").id),
        pair_ids=(pair_ids[0], pair_ids[1]),
        friction=friction,
        variable_friction=bool(patches),
        settings=settings,
        driven=driven,
    )
