"""The KUKA iiwa with the project's tactile hand or probe, as one URDF.

The iiwa model is pybullet_data's ``kuka_iiwa/model.urdf`` (the paper's LWR is
not shipped with PyBullet). The end effector (``assets/hand.urdf`` or
``assets/probe.urdf``) is grafted onto the flange by a fixed joint named
``wrist_ft_joint``, which carries the wrist force-torque sensor. The combined
URDF is written once to a cache directory (mesh paths made absolute) and
loaded as a single multibody: no constraints between separate bodies. It is
loaded with the inertias of the files (``URDF_USE_INERTIA_FROM_FILE``): the
hand's phalanges carry an "armature" inertia that keeps their explicit PD
torques stable at 1 ms (see ``assets/hand.urdf``).

Joint order: the 7 arm joints are joint indices 0..6 (link 6 is the flange
link ``lbr_iiwa_link_7``), then the fixed wrist joint, then the end
effector's joints. The "movable" joints (arm, then fingers) are the DOF order
that ``calculateJacobian`` and ``calculateInverseDynamics`` expect.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data

FLANGE_LINK = "lbr_iiwa_link_7"
FLANGE_OFFSET = 0.045  # metres from the flange link frame to the mounting face
FT_JOINT = "wrist_ft_joint"
IIWA_URDF = "kuka_iiwa/model.urdf"
#: A posture with the flange pointing down, about 0.55 m in front of the base.
DEFAULT_REST_POSTURE = (0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0)


@dataclass(frozen=True)
class EndEffectorSpec:
    """What the loader needs to know about an end-effector URDF.

    Attributes
    ----------
    urdf : str
        File name under ``emds_lab/sim/assets``.
    root_link : str
        The link attached to the flange (the wrist FT sensor's child).
    grasp_link : str
        Link carrying the grasp point (the DS state ``x``).
    grasp_offset : tuple of float, shape (3,)
        Grasp point in the grasp link's frame (m).
    tactile_links : tuple of str
        Links that report contacts as a tactile array.
    fingers : tuple of tuple of str
        Joint names of each finger, proximal first.
    finger_open, finger_closed : tuple of float
        Joint angles (rad) of one finger, proximal first, fully open/closed.
    """

    urdf: str
    root_link: str
    grasp_link: str
    grasp_offset: tuple[float, float, float]
    tactile_links: tuple[str, ...]
    fingers: tuple[tuple[str, ...], ...] = ()
    finger_open: tuple[float, ...] = ()
    finger_closed: tuple[float, ...] = ()


_FINGER_NAMES = ("thumb", "index", "middle")
END_EFFECTORS = {
    "hand": EndEffectorSpec(
        urdf="hand.urdf",
        root_link="palm",
        grasp_link="palm",
        grasp_offset=(0.0, 0.0, 0.095),
        tactile_links=("palm",)
        + tuple(f"{f}_{ph}" for f in _FINGER_NAMES for ph in ("proximal", "distal")),
        fingers=tuple((f"{f}_joint_0", f"{f}_joint_1") for f in _FINGER_NAMES),
        finger_open=(-0.3, 0.1),
        finger_closed=(1.3, 1.3),
    ),
    "probe": EndEffectorSpec(
        urdf="probe.urdf",
        root_link="probe",
        grasp_link="probe",
        grasp_offset=(0.0, 0.0, 0.155),
        tactile_links=("probe",),
    ),
}


@dataclass
class RobotHandle:
    """Indices of one loaded robot in one physics client.

    Attributes
    ----------
    body_id : int
    end_effector : str
        ``"hand"`` or ``"probe"``.
    movable_joints : tuple of int
        All non-fixed joints, arm first then fingers (the DOF order).
    arm_joints : tuple of int, length 7
    finger_joints : tuple of int
        All finger joints, finger by finger, proximal first.
    fingers : tuple of tuple of int
        Joint indices of each finger.
    tactile_links : dict of str to int
        Tactile link name -> link index.
    link_names : dict of int to str
        Link index -> name, for every link (-1 is the base).
    grasp_link : int
    grasp_offset : tuple of float, shape (3,)
    palm_link : int
        Link whose orientation the controller holds (the end effector root).
    ft_joint : int
        The fixed wrist joint with the force-torque sensor enabled.
    ee_links : tuple of int
        Links distal to the FT sensor (used to remove their weight).
    finger_open, finger_closed : array, shape (n_finger_joints,)
        Joint targets of all finger joints, fully open / closed.
    rest_posture : array, shape (7,)
        Arm posture used for IK rest pose and null-space stiffness.
    """

    body_id: int
    end_effector: str
    movable_joints: tuple[int, ...]
    arm_joints: tuple[int, ...]
    finger_joints: tuple[int, ...]
    fingers: tuple[tuple[int, ...], ...]
    tactile_links: dict[str, int]
    link_names: dict[int, str]
    grasp_link: int
    grasp_offset: tuple[float, float, float]
    palm_link: int
    ft_joint: int
    ee_links: tuple[int, ...]
    finger_open: np.ndarray = field(default_factory=lambda: np.zeros(0))
    finger_closed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rest_posture: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_REST_POSTURE))

    @property
    def n_dof(self) -> int:
        """Number of movable joints (arm + fingers)."""
        return len(self.movable_joints)


def _asset_path(name: str) -> Path:
    return Path(str(resources.files("emds_lab.sim") / "assets" / name))


def combined_urdf_text(end_effector: str) -> str:
    """The iiwa URDF with the end effector attached, as XML text.

    Raises
    ------
    ValueError
        If ``end_effector`` is not one of :data:`END_EFFECTORS`.
    """
    spec = _ee_spec(end_effector)
    return _combined_urdf_text(end_effector, spec.urdf, spec.root_link)


@functools.lru_cache(maxsize=8)
def _combined_urdf_text(end_effector: str, urdf: str, root_link: str) -> str:
    """:func:`combined_urdf_text` of one end-effector file, parsed once per process (a
    sweep worker builds two robots per trial)."""
    data_dir = Path(pybullet_data.getDataPath())
    iiwa_path = data_dir / IIWA_URDF
    robot = ET.parse(iiwa_path).getroot()
    for mesh in robot.iter("mesh"):
        mesh.set("filename", str((iiwa_path.parent / mesh.get("filename")).resolve()))
    ee = ET.parse(_asset_path(urdf)).getroot()
    known_materials = {m.get("name") for m in robot.findall("material")}
    for element in ee:
        if element.tag == "material" and element.get("name") in known_materials:
            continue
        robot.append(element)
    joint = ET.SubElement(robot, "joint", name=FT_JOINT, type="fixed")
    ET.SubElement(joint, "parent", link=FLANGE_LINK)
    ET.SubElement(joint, "child", link=root_link)
    ET.SubElement(joint, "origin", xyz=f"0 0 {FLANGE_OFFSET}", rpy="0 0 0")
    robot.set("name", f"iiwa_{end_effector}")
    return ET.tostring(robot, encoding="unicode")


def combined_urdf_path(end_effector: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """Write (once) and return the path of the combined URDF.

    The file name holds a hash of its content, so concurrent processes and
    edited assets never share a stale file.
    """
    text = combined_urdf_text(end_effector)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    directory = Path(cache_dir or Path(tempfile.gettempdir()) / "emds_lab_urdf")
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"iiwa_{end_effector}_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return path


def _ee_spec(end_effector: str) -> EndEffectorSpec:
    try:
        return END_EFFECTORS[end_effector]
    except KeyError:
        raise ValueError(
            f"robot.end_effector is {end_effector!r}; expected one of {sorted(END_EFFECTORS)}"
        ) from None


def load_robot(
    client_id: int,
    end_effector: str = "hand",
    base_position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    base_yaw: float = 0.0,
    rest_posture: tuple[float, ...] = DEFAULT_REST_POSTURE,
) -> RobotHandle:
    """Load the iiwa with its end effector (fixed base) and prepare it.

    The arm is put in ``rest_posture``, the fingers open; the default
    velocity motors of every joint are disabled (ready for torque control:
    without torques the robot falls), and the wrist force-torque sensor is
    enabled.

    Parameters
    ----------
    client_id : int
        PyBullet physics client.
    end_effector : {"hand", "probe"}
    base_position : tuple of float, shape (3,)
        World position of the robot base (link 0 frame).
    base_yaw : float
        Rotation of the base about world z (rad).
    rest_posture : tuple of float, shape (7,)
        Initial arm joint angles (rad).

    Returns
    -------
    RobotHandle
    """
    spec = _ee_spec(end_effector)
    if len(rest_posture) != 7:
        raise ValueError(f"robot.rest_posture must have 7 angles, got {rest_posture!r}")
    body = p.loadURDF(
        str(combined_urdf_path(end_effector)),
        basePosition=list(base_position),
        baseOrientation=p.getQuaternionFromEuler([0.0, 0.0, base_yaw]),
        useFixedBase=True,
        flags=p.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client_id,
    )
    joint_by_name: dict[str, int] = {}
    link_names: dict[int, str] = {-1: "lbr_iiwa_link_0"}
    movable: list[int] = []
    parents: dict[int, int] = {}
    for j in range(p.getNumJoints(body, physicsClientId=client_id)):
        info = p.getJointInfo(body, j, physicsClientId=client_id)
        joint_by_name[info[1].decode()] = j
        link_names[j] = info[12].decode()
        parents[j] = info[16]
        if info[2] != p.JOINT_FIXED:
            movable.append(j)
    link_by_name = {name: idx for idx, name in link_names.items()}
    arm = tuple(movable[:7])
    fingers = tuple(tuple(joint_by_name[n] for n in finger) for finger in spec.fingers)
    finger_joints = tuple(j for finger in fingers for j in finger)
    ft_joint = joint_by_name[FT_JOINT]
    ee_links = tuple(j for j in link_names if j >= 0 and _descends_from(j, ft_joint, parents))
    handle = RobotHandle(
        body_id=body,
        end_effector=end_effector,
        movable_joints=tuple(movable),
        arm_joints=arm,
        finger_joints=finger_joints,
        fingers=fingers,
        tactile_links={name: link_by_name[name] for name in spec.tactile_links},
        link_names=link_names,
        grasp_link=link_by_name[spec.grasp_link],
        grasp_offset=spec.grasp_offset,
        palm_link=link_by_name[spec.root_link],
        ft_joint=ft_joint,
        ee_links=ee_links,
        finger_open=np.array(spec.finger_open * len(fingers), dtype=float),
        finger_closed=np.array(spec.finger_closed * len(fingers), dtype=float),
        rest_posture=np.array(rest_posture, dtype=float),
    )
    q0 = np.concatenate([handle.rest_posture, handle.finger_open])
    sync_configuration(client_id, handle, q0)
    p.setJointMotorControlArray(
        body,
        list(movable),
        p.VELOCITY_CONTROL,
        forces=[0.0] * len(movable),
        physicsClientId=client_id,
    )
    p.enableJointForceTorqueSensor(body, ft_joint, True, physicsClientId=client_id)
    return handle


def _descends_from(link: int, joint: int, parents: dict[int, int]) -> bool:
    """True if ``link`` is ``joint``'s child link or below it."""
    while link >= 0:
        if link == joint:
            return True
        link = parents[link]
    return False


def joint_positions(client_id: int, handle: RobotHandle) -> np.ndarray:
    """Positions of all movable joints (arm then fingers).

    Returns
    -------
    array, shape (n_dof,)
    """
    states = p.getJointStates(handle.body_id, handle.movable_joints, physicsClientId=client_id)
    return np.array([s[0] for s in states])


def sync_configuration(client_id: int, handle: RobotHandle, q_all) -> None:
    """Copy joint positions into a client (e.g. the cloned world), velocities zero.

    Parameters
    ----------
    client_id : int
    handle : RobotHandle
        The robot as loaded in ``client_id``.
    q_all : array, shape (n_dof,)
        Positions of the movable joints in ``handle.movable_joints`` order.
    """
    if len(q_all) != handle.n_dof:
        raise ValueError(
            f"q_all has {len(q_all)} values; the {handle.end_effector} robot has "
            f"{handle.n_dof} movable joints"
        )
    p.resetJointStatesMultiDof(
        handle.body_id,
        list(handle.movable_joints),
        [[float(q)] for q in q_all],
        physicsClientId=client_id,
    )
