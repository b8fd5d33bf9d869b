"""ROS bags as logs: ``sensor_msgs/msg/JointState`` resampled to a model's rate.

``robofdc diagnose --load-model M --input BAG`` reads a ROS 1 ``.bag`` file or a ROS 2
bag directory (the one holding ``metadata.yaml``; sqlite3 or MCAP storage) with the
``rosbags`` package (pure Python, no ROS install). The
result is the columns dictionary :func:`robofdc.logs.read_columns` returns for a CSV
file (``t``, ``q1..qn``, ``tau1..n``), so that :func:`robofdc.logs.validate_log` and
the classification run on it unchanged.

Rules:

* **Topic.** ``topic=`` (CLI ``--topic``), else the first by name of the bag's
  ``sensor_msgs/msg/JointState`` topics. A bag without one, a topic the bag does not
  have, of another type, or without messages is refused.
* **Joints.** ``position`` gives ``q`` (rad), ``effort`` the torque (N*m); joint
  ``j`` of the robot (``RobotModel.joint_names``, ``joint1..joint6`` for the PUMA 560)
  is the message entry of the same name, looked up in every message (the order of
  ``name`` may differ from message to message). ``joint_names=`` (CLI
  ``--joint-names``) maps the bag's names instead: ``BAG=ROBOT`` pairs separated by
  commas, one per robot joint, ``ROBOT`` a joint name of the robot or its number
  ``1..n`` (``--joint-names shoulder=joint1,elbow=joint2,...``; :func:`parse_joint_map`).
  Other names of a message (a gripper's fingers) are ignored. A robot joint missing
  from a message, a map naming an unknown joint or missing one, an empty ``effort``
  field, ``position`` / ``effort`` of another length than ``name`` and non-finite
  values are refused.
* **Stamps.** A message's time is its ``header.stamp`` when every message of the topic
  has a non-zero one, else the bag's receive time (for every message: the two clocks
  are not mixed). The stamps must be strictly increasing, and no gap between two
  messages may exceed one window of the model (``max_gap_s``, the model's
  ``window_ticks * dt``).
* **Resampling.** On the grid ``t_k = k dt`` (s, from the first stamp, which becomes
  ``t = 0``; ``k = 0 .. K`` with ``t_K`` the last grid point at or before the last
  stamp), position and effort are both linearly interpolated between the two messages
  around ``t_k`` (stamps in integer nanoseconds). A message on a grid point gives its
  values exactly; so a bag recorded at the model's rate reads back to the log it was
  written from.

Every refusal is one :class:`~robofdc.errors.ConfigError` line naming the argument
(``--input``, ``--topic`` or ``--joint-names``); a bag the reader cannot open or decode
is refused as unreadable.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robofdc.errors import ConfigError, bad

#: Suffix of a ROS 1 bag file.
BAG_SUFFIX = ".bag"
#: File that makes a directory a ROS 2 bag.
ROS2_METADATA = "metadata.yaml"
#: The message type read.
JOINT_STATE = "sensor_msgs/msg/JointState"
_NS = 1_000_000_000


class BagLog(NamedTuple):
    """Joint states read from a bag, resampled to the model's rate.

    Attributes
    ----------
    columns : dict of str -> ndarray of shape (n_steps,)
        ``t`` (s, from the first stamp), ``q1..qn`` (rad), ``tau1..n`` (N*m): the
        schema of :func:`robofdc.logs.read_columns`.
    topic : str
        The topic read.
    stamps : str
        ``"header"`` (``header.stamp``) or ``"receive"`` (the bag's receive time).
    t0_ns : int
        The first stamp, ns (``t = 0``).
    n_messages : int
        Messages read.
    joints : dict of str -> str
        Robot joint name -> the bag's joint name, in the robot's order.
    """

    columns: dict
    topic: str
    stamps: str
    t0_ns: int
    n_messages: int
    joints: dict

    def describe(self) -> str:
        """One JSON line for a log's metadata: topic, stamps, first stamp, messages,
        joints."""
        return json.dumps({"topic": self.topic, "stamps": self.stamps, "t0_ns": self.t0_ns,
                           "messages": self.n_messages, "joints": self.joints})


def is_bag(path: str | Path) -> bool:
    """True for a path ending in ``.bag`` or a directory holding ``metadata.yaml``."""
    p = Path(path)
    return p.suffix.lower() == BAG_SUFFIX or (p.is_dir() and (p / ROS2_METADATA).is_file())


def parse_joint_map(text: str, robot_joints: Sequence[str]) -> dict[str, str]:
    """Read ``--joint-names``: ``BAG=ROBOT`` pairs, comma-separated, one per robot joint.

    Parameters
    ----------
    text : str
        E.g. ``"shoulder=joint1,elbow=joint2,..."``; ``ROBOT`` is a joint name of the
        robot or its number ``1..n``. Spaces around names are dropped.
    robot_joints : sequence of str
        The robot's joint names, in order (``RobotModel.joint_names``).

    Returns
    -------
    dict of str -> str
        Robot joint name -> bag joint name, in the robot's order.

    Raises
    ------
    ConfigError
        A pair not of the form ``BAG=ROBOT``, an unknown robot joint, a joint or a bag
        name given twice, or a robot joint left out.
    """
    robot = list(robot_joints)
    number = {str(j): name for j, name in enumerate(robot, start=1)}
    form = f"BAG=ROBOT pairs separated by commas, ROBOT one of {robot} or 1..{len(robot)}"
    out: dict[str, str] = {}
    for item in str(text).split(","):
        bag_name, eq, target = (s.strip() for s in item.partition("="))
        if not eq or not bag_name or not target:
            raise bad("--joint-names", form, item)
        joint = target if target in robot else number.get(target)
        if joint is None:
            raise bad("--joint-names", f"robot joints among {robot} (or 1..{len(robot)})",
                      f"{item.strip()}: unknown joint {target!r}")
        if joint in out:
            raise bad("--joint-names", "each robot joint once", f"{joint} twice in {text!r}")
        if bag_name in out.values():
            raise bad("--joint-names", "each bag joint once", f"{bag_name} twice in {text!r}")
        out[joint] = bag_name
    missing = [j for j in robot if j not in out]
    if missing:
        raise bad("--joint-names", f"a bag joint for every robot joint {robot}",
                  f"{text!r}: missing {missing}")
    return {j: out[j] for j in robot}


def resample(t_ns: np.ndarray, position: np.ndarray, effort: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear interpolation of position and effort on the grid ``t_k = k dt``.

    Parameters
    ----------
    t_ns : ndarray of int of shape (n_messages,)
        Stamps, ns from the first (``t_ns[0] == 0``), strictly increasing.
    position : ndarray of shape (n_messages, n_joints)
        Joint positions, rad.
    effort : ndarray of shape (n_messages, n_joints)
        Joint torques, N*m.
    dt : float
        The model's sample period, s.

    Returns
    -------
    t : ndarray of shape (n_steps,)
        ``k * dt``, s, for every ``k`` with ``round(k * dt * 1e9) <= t_ns[-1]``.
    q : ndarray of shape (n_steps, n_joints)
        Position at ``t``, rad: equal to a message's when its stamp is on the grid.
    tau : ndarray of shape (n_steps, n_joints)
        Effort at ``t``, N*m, interpolated the same way.
    """
    dt_ns = dt * _NS
    last = int(t_ns[-1])
    n = int(np.floor(last / dt_ns)) + 1
    while round(n * dt_ns) <= last:
        n += 1
    while n > 1 and round((n - 1) * dt_ns) > last:
        n -= 1
    grid = np.round(np.arange(n) * dt_ns)
    x = np.asarray(t_ns, dtype=np.float64)  # exact: integers below 2**53 ns (104 days)

    def interp(values: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(grid, x, values[:, j]) for j in range(values.shape[1])],
                        axis=-1)

    return np.arange(n) * dt, interp(position), interp(effort)


def read_bag(path: str | Path, *, robot_joints: Sequence[str], dt: float, max_gap_s: float,
             topic: str | None = None, joint_names: str | None = None) -> BagLog:
    """Joint states of a ROS 1 or ROS 2 bag as a log of the model's rate.

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file (ROS 1) or a ROS 2 bag directory (with ``metadata.yaml``).
    robot_joints : sequence of str
        The model's joint names, in order (``RobotModel.joint_names``); ``n`` of them.
    dt : float
        The model's sample period, s (the resampling grid).
    max_gap_s : float
        Longest interval allowed between two messages, s (one window of the model).
    topic : str, optional
        The ``sensor_msgs/msg/JointState`` topic; default the first by name.
    joint_names : str, optional
        ``--joint-names`` map (:func:`parse_joint_map`); default: the robot's names.

    Returns
    -------
    BagLog
        ``columns`` holds ``t`` (s, shape (n_steps,)), ``q1..qn`` (rad) and
        ``tau1..n`` (N*m) resampled by the module's rule.

    Raises
    ------
    ConfigError
        See the module docs: unreadable bag, no or a wrong topic, unknown or missing
        joint names, empty effort, stamps that do not increase, a gap over
        ``max_gap_s``.
    """
    p = Path(path)
    if not p.exists():
        raise bad("--input", "an existing ROS bag (.bag file or directory with "
                  f"{ROS2_METADATA})", str(p))
    robot = list(robot_joints)
    joints = parse_joint_map(joint_names, robot) if joint_names is not None else \
        {j: j for j in robot}
    wanted = list(joints.values())
    n = len(robot)
    with closing(_joint_states(p, topic)) as stream:
        chosen, count = next(stream)
        recv = np.empty(count, dtype=np.int64)
        head = np.empty(count, dtype=np.int64)
        pos = np.empty((count, n))
        eff = np.empty((count, n))
        index: dict[tuple, np.ndarray] = {}
        k = -1
        for k, (t, msg) in enumerate(stream):
            if k >= count:  # more than the index announced: grow
                count = max(2 * k, 16)
                recv, head = np.resize(recv, count), np.resize(head, count)
                pos, eff = np.resize(pos, (count, n)), np.resize(eff, (count, n))
            names = tuple(msg.name)
            cols = index.get(names)
            where = f"{p}: {chosen} message {k}"
            if cols is None:
                cols = index[names] = _columns(names, wanted, joints, joint_names, where)
            pos[k] = _field(msg.position, len(names), cols, "position", where)
            eff[k] = _field(msg.effort, len(names), cols, "effort", where)
            recv[k] = t
            head[k] = int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)
    m = k + 1
    if m == 0:
        raise bad("--topic", "a topic with messages", f"{p}: {chosen} has none")
    recv, head, pos, eff = recv[:m], head[:m], pos[:m], eff[:m]
    stamps = "header" if np.all(head != 0) else "receive"
    ts = head if stamps == "header" else recv
    d = np.diff(ts)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise bad("--input", f"strictly increasing message stamps ({stamps} time)",
                  f"{p}: {chosen} message {i + 1} at t = {(ts[i + 1] - ts[0]) / _NS:.9f} s "
                  f"after message {i} at t = {(ts[i] - ts[0]) / _NS:.9f} s")
    if d.size and np.max(d) > max_gap_s * _NS * (1 + 1e-9):
        i = int(np.argmax(d))
        raise bad("--input", f"no gap between messages longer than one window of the model "
                  f"({max_gap_s * 1e3:g} ms)",
                  f"{p}: {chosen} {d[i] / 1e6:g} ms between message {i} and {i + 1} "
                  f"(t = {(ts[i] - ts[0]) / _NS:g} s)")
    t, q, tau = resample(ts - ts[0], pos, eff, dt)
    columns: dict[str, np.ndarray] = {"t": t}
    columns.update({f"q{j}": q[:, j - 1] for j in range(1, n + 1)})
    columns.update({f"tau{j}": tau[:, j - 1] for j in range(1, n + 1)})
    return BagLog(columns, chosen, stamps, int(ts[0]), m, dict(joints))


# --- reading -----------------------------------------------------------------------------

def _joint_states(p: Path, topic: str | None) -> Iterator[Any]:
    """Yield ``(topic, announced message count)``, then ``(receive time ns, message)``.

    Every failure of the reader (open, index, decode, close) is a one-line refusal;
    the consumer's own errors are not caught here (they are raised outside this frame).
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
        with AnyReader([p], default_typestore=get_typestore(Stores.LATEST)) as reader:
            chosen = _choose_topic(p, {name: info.msgtype for name, info
                                       in reader.topics.items()}, topic)
            conns = [c for c in reader.connections if c.topic == chosen]
            yield chosen, int(sum(c.msgcount for c in conns))
            for conn, t, raw in reader.messages(connections=conns):
                yield int(t), reader.deserialize(raw, conn.msgtype)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 -- any reader failure is an unreadable bag
        text = str(exc).splitlines()[0] if str(exc).strip() else ""
        raise bad("--input", "a readable ROS 1 .bag or ROS 2 bag directory",
                  f"{p}: {type(exc).__name__}: {text}".rstrip(": ")) from None


def _choose_topic(p: Path, types: Mapping[str, str | None], topic: str | None) -> str:
    states = sorted(name for name, typ in types.items() if typ == JOINT_STATE)
    if topic is None:
        if not states:
            raise bad("--input", f"a bag with a {JOINT_STATE} topic",
                      f"{p}: topics {dict(sorted(types.items()))}")
        return states[0]
    if topic not in types:
        raise bad("--topic", f"a {JOINT_STATE} topic of the bag (one of {states})",
                  f"{p}: {topic}")
    if types[topic] != JOINT_STATE:
        raise bad("--topic", f"a {JOINT_STATE} topic (one of {states})",
                  f"{p}: {topic} is {types[topic]}")
    return topic


def _columns(names: tuple, wanted: Sequence[str], joints: Mapping[str, str],
             joint_names: str | None, where: str) -> np.ndarray:
    """Index into a message's ``name`` of each robot joint (in the robot's order)."""
    if len(set(names)) != len(names):
        dup = sorted({x for x in names if names.count(x) > 1})
        raise bad("--input", "distinct joint names in a JointState message",
                  f"{where}: {dup} repeated")
    missing = [b for b in wanted if b not in names]
    if missing:
        if joint_names is not None:
            raise bad("--joint-names", f"names the bag's messages hold ({list(names)})",
                      f"{where}: no {missing}")
        raise bad("--input", f"JointState names holding the robot's joints {list(joints)} "
                  "(or a --joint-names BAG=ROBOT,... map)",
                  f"{where}: names {list(names)}, missing {missing}")
    return np.array([names.index(b) for b in wanted], dtype=np.int64)


def _field(values: Any, n_names: int, cols: np.ndarray, field: str, where: str
           ) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        raise bad("--input", f"a {field} value per joint (the {field} field is empty)",
                  where)
    if a.shape != (n_names,):
        raise bad("--input", f"one {field} value per name ({n_names})",
                  f"{where}: {a.size} values")
    out = a[cols]
    if not np.all(np.isfinite(out)):
        raise bad("--input", f"finite {field} values", f"{where}: {out.tolist()}")
    return out


__all__ = ["BAG_SUFFIX", "BagLog", "JOINT_STATE", "ROS2_METADATA", "is_bag",
           "parse_joint_map", "read_bag", "resample"]
