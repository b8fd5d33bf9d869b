"""ROS bags as logs (``robofdc.bags``): JointState read back exactly, joints by name, the
resampling rule, one-line refusals, and a bag classified exactly as its CSV."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from robofdc.bags import JOINT_STATE, is_bag, parse_joint_map, read_bag, resample
from robofdc.cli import main
from robofdc.errors import ConfigError
from robofdc.io import read_table

JOINTS = [f"joint{j}" for j in range(1, 7)]  # the PUMA 560's
DT, WINDOW = 1e-3, 20  # the tiny_toml model's: 1 kHz, windows of 20 ticks
T0 = 1_700_000_000 * 10**9  # a wall-clock first stamp, ns
KINDS = ("ros1", "sqlite3", "mcap")
TYPESTORES = {"ros1": get_typestore(Stores.ROS1_NOETIC),
              "ros2": get_typestore(Stores.ROS2_HUMBLE)}


def write_bag(path, kind, stamps_ns, names, position, effort, *, receive_ns=None,
              topic="/joint_states", extra_topics=()):
    """A bag of JointState messages (message k: names[k], position[k], effort[k]).

    ``stamps_ns`` are the header stamps (0: unset); ``receive_ns`` the bag's times
    (default the stamps, plus 0.01 to 0.3 ms of jitter: reading them instead of the
    header would not give the values back exactly).
    """
    path = Path(path)
    ts = TYPESTORES["ros1" if kind == "ros1" else "ros2"]
    JS = ts.types[JOINT_STATE]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    if receive_ns is None:
        jitter = np.random.default_rng(7).integers(10_000, 300_000, stamps_ns.size)
        receive_ns = np.maximum.accumulate(stamps_ns + jitter)
    writer = Writer1(path) if kind == "ros1" else Writer2(
        path, version=9,
        storage_plugin=StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3)
    serialize = ts.serialize_ros1 if kind == "ros1" else ts.serialize_cdr
    with writer as w:
        conn = w.add_connection(topic, JOINT_STATE, typestore=ts)
        for name, typ in extra_topics:
            w.add_connection(name, typ, typestore=ts)
        for k, stamp in enumerate(stamps_ns.tolist()):
            head = {"stamp": Time(sec=stamp // 10**9, nanosec=stamp % 10**9), "frame_id": ""}
            if kind == "ros1":
                head["seq"] = k
            msg = JS(header=Header(**head), name=list(names[k]),
                     position=np.asarray(position[k], dtype=np.float64),
                     velocity=np.zeros(0), effort=np.asarray(effort[k], dtype=np.float64))
            w.write(conn, int(receive_ns[k]), serialize(msg, JOINT_STATE))
    return path


def bag_from_log(path, kind, t, q, tau, names=JOINTS, shuffle=False, extra=None, **kw):
    """A bag of a log (t in s on the 1 kHz grid; q, tau (n, 6)): one message per row,
    header stamps ``T0 + t``; ``shuffle`` permutes each message's names (and values);
    ``extra`` adds a joint of that name (value 9.0) to every message."""
    rng = np.random.default_rng(11)
    all_names, pos, eff = [], [], []
    for k in range(len(t)):
        nm, p, e = list(names), list(q[k]), list(tau[k])
        if extra:
            nm, p, e = nm + [extra], p + [9.0], e + [9.0]
        order = rng.permutation(len(nm)) if shuffle else np.arange(len(nm))
        all_names.append([nm[i] for i in order])
        pos.append([p[i] for i in order])
        eff.append([e[i] for i in order])
    stamps = T0 + np.round(np.asarray(t) * 1e9).astype(np.int64)
    return write_bag(path, kind, stamps, all_names, pos, eff, **kw)


def _read(path, **kw):
    return read_bag(path, robot_joints=JOINTS, dt=DT, max_gap_s=WINDOW * DT, **kw)


@pytest.fixture(scope="module")
def log():
    """A synthetic 300-sample log at 1 kHz (t, q, tau) as robofdc simulate's t."""
    rng = np.random.default_rng(0)
    n = 300
    return {"t": np.arange(n) * DT, "q": rng.normal(size=(n, 6)),
            "tau": 10 * rng.normal(size=(n, 6))}


def _same_columns(cols, log):
    assert list(cols) == ["t"] + [f"q{j}" for j in range(1, 7)] + \
        [f"tau{j}" for j in range(1, 7)]
    np.testing.assert_array_equal(cols["t"], log["t"])
    for j in range(1, 7):
        np.testing.assert_array_equal(cols[f"q{j}"], log["q"][:, j - 1])
        np.testing.assert_array_equal(cols[f"tau{j}"], log["tau"][:, j - 1])


# --- reading back ------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_a_bag_of_a_log_reads_back_exactly(tmp_path, log, kind):
    path = bag_from_log(tmp_path / ("b.bag" if kind == "ros1" else "b"), kind,
                        log["t"], log["q"], log["tau"])
    assert is_bag(path)
    got = _read(path)
    _same_columns(got.columns, log)
    assert (got.topic, got.stamps, got.t0_ns, got.n_messages) == \
        ("/joint_states", "header", T0, 300)
    assert got.joints == {j: j for j in JOINTS}


def test_receive_time_when_the_header_stamps_are_zero(tmp_path, log):
    receive = T0 + np.round(log["t"] * 1e9).astype(np.int64)
    path = write_bag(tmp_path / "b", "sqlite3", np.zeros(300, dtype=np.int64),
                     [JOINTS] * 300, log["q"], log["tau"], receive_ns=receive)
    got = _read(path)
    assert got.stamps == "receive" and got.t0_ns == T0
    _same_columns(got.columns, log)
    # one unset header stamp is enough: the two clocks are never mixed
    header = T0 + 5 * 10**9 + np.round(log["t"] * 0.9e9).astype(np.int64)
    header[150] = 0
    path = write_bag(tmp_path / "c", "mcap", header, [JOINTS] * 300, log["q"], log["tau"],
                     receive_ns=receive)
    got = _read(path)
    assert got.stamps == "receive" and got.t0_ns == T0
    _same_columns(got.columns, log)


def test_off_grid_messages_are_linearly_interpolated(tmp_path):
    # 400 Hz messages starting at an arbitrary stamp, with up to 0.4 ms of jitter:
    # a signal linear in time comes back linear on the 1 kHz grid from the first stamp
    rng = np.random.default_rng(3)
    rel = np.round((np.arange(120) * 2.5e-3 + rng.uniform(0, 4e-4, 120)) * 1e9).astype(np.int64)
    rel -= rel[0]
    s = rel / 1e9
    q = np.outer(s, np.arange(1, 7)) + 0.5
    tau = np.outer(s, -np.arange(1, 7)) - 2.0
    path = write_bag(tmp_path / "b", "mcap", T0 + 123_456 + rel, [JOINTS] * 120, q, tau)
    cols = _read(path).columns
    n = int(rel[-1] // 1_000_000) + 1
    assert cols["t"].size == n and cols["t"][-1] <= s[-1]
    np.testing.assert_allclose(cols["q3"], 0.5 + 3 * cols["t"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cols["tau5"], -2.0 - 5 * cols["t"], rtol=0, atol=1e-12)
    # the rule itself: numpy's linear interpolation at k * dt
    t, qq, tt = resample(rel, q, tau, DT)
    np.testing.assert_array_equal(t, np.arange(n) * DT)
    np.testing.assert_array_equal(qq[:, 1], np.interp(np.arange(n) * 1e6, rel, q[:, 1]))
    np.testing.assert_array_equal(tt[:, 0], np.interp(np.arange(n) * 1e6, rel, tau[:, 0]))


def test_joints_are_matched_by_name_whatever_the_message_order(tmp_path, log):
    # every message lists the joints in its own order, and a gripper joint besides
    path = bag_from_log(tmp_path / "b.bag", "ros1", log["t"], log["q"], log["tau"],
                        shuffle=True, extra="finger")
    _same_columns(_read(path).columns, log)


def test_a_joint_names_map(tmp_path, log):
    bag_names = ["waist", "shoulder", "elbow", "wrist_roll", "wrist_pitch", "flange"]
    path = bag_from_log(tmp_path / "b", "sqlite3", log["t"], log["q"], log["tau"],
                        names=bag_names, shuffle=True)
    pairs = ",".join(f"{b}=joint{j}" for j, b in enumerate(bag_names, start=1))
    got = _read(path, joint_names=pairs)
    _same_columns(got.columns, log)
    assert got.joints == dict(zip(JOINTS, bag_names))
    # the same by joint numbers, in another order, with spaces
    numbered = " , ".join(f"{b} = {j}" for j, b in reversed(list(enumerate(bag_names, 1))))
    _same_columns(_read(path, joint_names=numbered).columns, log)
    # swapping two names swaps the columns
    swapped = pairs.replace("waist=joint1", "waist=joint2").replace("shoulder=joint2",
                                                                       "shoulder=joint1")
    cols = _read(path, joint_names=swapped).columns
    np.testing.assert_array_equal(cols["q1"], log["q"][:, 1])
    np.testing.assert_array_equal(cols["tau2"], log["tau"][:, 0])


@pytest.mark.parametrize("text, words", [
    ("a=joint1,b=joint2", "missing ['joint3'"),
    ("a=joint1,b=joint1,c=joint3,d=joint4,e=joint5,f=joint6", "each robot joint once"),
    ("a=joint1,a=joint2,c=joint3,d=joint4,e=joint5,f=joint6", "each bag joint once"),
    ("a=joint1,b=joint2,c=joint3,d=joint4,e=joint5,f=joint7", "unknown joint 'joint7'"),
    ("a=1,b=2,c=3,d=4,e=5,f=0", "unknown joint '0'"),
    ("a,b=joint2", "BAG=ROBOT pairs"),
    ("", "BAG=ROBOT pairs"),
])
def test_bad_joint_names_maps(text, words):
    with pytest.raises(ConfigError) as e:
        parse_joint_map(text, JOINTS)
    msg = str(e.value)
    assert msg.startswith("--joint-names: expected ") and "\n" not in msg and words in msg, msg


# --- refusals ----------------------------------------------------------------------------

def _refused(flag, words, path, **kw):
    with pytest.raises(ConfigError) as e:
        _read(path, **kw)
    msg = str(e.value)
    assert msg.startswith(f"{flag}: expected ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


def test_topics_missing_of_another_type_or_none(tmp_path, log):
    path = bag_from_log(tmp_path / "b", "sqlite3", log["t"], log["q"], log["tau"],
                        topic="/arm/joint_states",
                        extra_topics=[("/tf", "tf2_msgs/msg/TFMessage"),
                                      ("/a/joint_states", JOINT_STATE)])
    _refused("--topic", ["/nope", "one of ['/a/joint_states', '/arm/joint_states']"], path,
             topic="/nope")
    _refused("--topic", ["/tf is tf2_msgs/msg/TFMessage"], path, topic="/tf")
    # the default is the first JointState topic by name: /a/joint_states, which is empty
    _refused("--topic", ["/a/joint_states has none"], path)
    _same_columns(_read(path, topic="/arm/joint_states").columns, log)
    none = tmp_path / "none.bag"  # no JointState topic at all
    ts = TYPESTORES["ros1"]
    with Writer1(none) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        w.write(c, T0, ts.serialize_ros1(ts.types["std_msgs/msg/String"](data="hi"),
                                         "std_msgs/msg/String"))
    _refused("--input", [f"a bag with a {JOINT_STATE} topic", "/chatter"], none)


def test_unknown_or_missing_joint_names(tmp_path, log):
    path = bag_from_log(tmp_path / "b", "mcap", log["t"], log["q"], log["tau"],
                        names=["j1", "j2", "j3", "j4", "j5", "j6"])
    _refused("--input", ["joint1", "missing ['joint1', 'joint2'", "--joint-names"], path)
    pairs = "j1=joint1,j2=joint2,j3=joint3,j4=joint4,j5=joint5,elbow=joint6"
    _refused("--joint-names", ["message 0: no ['elbow']"], path, joint_names=pairs)
    five = bag_from_log(tmp_path / "five", "sqlite3", log["t"], log["q"][:, :5],
                        log["tau"][:, :5], names=JOINTS[:5])
    _refused("--input", ["missing ['joint6']"], five)


def test_stamps_that_go_back_or_repeat(tmp_path, log):
    stamps = T0 + np.round(log["t"] * 1e9).astype(np.int64)
    for k, value in ((100, stamps[98]), (100, stamps[99])):
        s = stamps.copy()
        s[k] = value
        path = write_bag(tmp_path / f"b{k}{value}", "sqlite3", s, [JOINTS] * 300, log["q"],
                         log["tau"], receive_ns=stamps)
        _refused("--input", ["strictly increasing message stamps (header time)",
                             "message 100 at"], path)


def test_gaps_longer_than_one_window(tmp_path, log):
    keep = np.ones(300, dtype=bool)
    keep[101:121] = False  # 21 ms between messages 100 and 101 of the bag: refused
    path = bag_from_log(tmp_path / "gap", "mcap", log["t"][keep], log["q"][keep],
                        log["tau"][keep])
    _refused("--input", ["longer than one window of the model (20 ms)",
                         "21 ms between message 100 and 101", "t = 0.1 s"], path)
    keep[120] = True  # a 20 ms gap, one window: accepted, interpolated across
    path = bag_from_log(tmp_path / "window", "mcap", log["t"][keep], log["q"][keep],
                        log["tau"][keep])
    cols = _read(path).columns
    np.testing.assert_array_equal(cols["t"], log["t"])
    np.testing.assert_array_equal(cols["q1"][keep], log["q"][keep, 0])
    np.testing.assert_allclose(cols["q1"][110], log["q"][[100, 120], 0].mean(), atol=1e-14)


def test_empty_effort_wrong_lengths_and_non_finite_values(tmp_path, log):
    stamps = T0 + np.round(log["t"] * 1e9).astype(np.int64)
    eff = [list(r) for r in log["tau"]]
    eff[5] = []
    path = write_bag(tmp_path / "noeff", "mcap", stamps, [JOINTS] * 300, log["q"], eff)
    _refused("--input", ["the effort field is empty", "message 5"], path)
    pos = [list(r) for r in log["q"]]
    pos[7] = pos[7][:4]
    path = write_bag(tmp_path / "short.bag", "ros1", stamps, [JOINTS] * 300, pos, log["tau"])
    _refused("--input", ["one position value per name (6)", "message 7: 4 values"], path)
    eff = log["tau"].copy()
    eff[9, 2] = np.nan
    path = write_bag(tmp_path / "nan", "sqlite3", stamps, [JOINTS] * 300, log["q"], eff)
    _refused("--input", ["finite effort values", "message 9"], path)
    dup = [JOINTS[:5] + ["joint1"]] * 300
    path = write_bag(tmp_path / "dup", "sqlite3", stamps, dup, log["q"], log["tau"])
    _refused("--input", ["distinct joint names", "['joint1'] repeated"], path)


def test_unreadable_bags(tmp_path, log):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\nnot really a bag")
    _refused("--input", ["a readable ROS 1 .bag or ROS 2 bag directory", "junk.bag"], junk)
    d = tmp_path / "junk"
    d.mkdir()
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    assert is_bag(d)
    _refused("--input", ["a readable ROS 1 .bag or ROS 2 bag directory"], d)
    good = bag_from_log(tmp_path / "good.bag", "ros1", log["t"], log["q"], log["tau"])
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    _refused("--input", ["a readable ROS 1 .bag"], cut)
    gone = bag_from_log(tmp_path / "gone", "sqlite3", log["t"], log["q"], log["tau"])
    for f in gone.glob("*.db3"):
        f.unlink()
    _refused("--input", ["a readable ROS 1 .bag or ROS 2 bag directory"], gone)
    _refused("--input", ["an existing ROS bag"], tmp_path / "nope.bag")


# --- the command line, end to end --------------------------------------------------------

@pytest.fixture(scope="module")
def env(tmp_path_factory, tiny_toml):
    """A tiny saved model (200 windows: quick; its accuracy does not matter here) and a
    simulated recording (actuator fault on joint 2) as a plain CSV."""
    d = tmp_path_factory.mktemp("bags")
    cfg = d / "tiny.toml"
    cfg.write_text(tiny_toml)
    model = d / "tiny.rfdc"
    assert main(["diagnose", "--config", str(cfg), "--samples", "200", "--seed", "1",
                 "--out", str(d / "train"), "--save-model", str(model)]) == 0
    scaled = d / "scaled.toml"
    scaled.write_text('[model]\nsource = "scaled"\n')
    sim = d / "sim.parquet"
    assert main(["simulate", "--config", str(scaled), "--duration", "0.6", "--fault",
                 "actuator", "--joint", "2", "--magnitude", "5", "--onset", "0.3",
                 "--seed", "3", "--out", str(sim)]) == 0
    cols, _ = read_table(sim)
    q = np.column_stack([cols[f"y{j}"] for j in range(1, 7)])
    tau = np.column_stack([cols[f"tau_meas{j}"] for j in range(1, 7)])
    csv = d / "plain.csv"
    names = ["t"] + [f"q{j}" for j in range(1, 7)] + [f"tau{j}" for j in range(1, 7)]
    np.savetxt(csv, np.column_stack([cols["t"], q, tau]), delimiter=",",
               header=",".join(names), comments="", fmt="%.17g")
    return {"dir": d, "model": model, "csv": csv, "t": cols["t"], "q": q, "tau": tau}


def _diagnose(env, log, out, *extra):
    return main(["diagnose", "--load-model", str(env["model"]), "--input", str(log),
                 "--out", str(out), *extra])


def test_a_ros2_bag_is_classified_exactly_as_its_csv(env, capsys):
    d = env["dir"]
    assert _diagnose(env, env["csv"], d / "pred_csv") == 0
    bag = bag_from_log(d / "run_bag", "sqlite3", env["t"], env["q"], env["tau"],
                       shuffle=True, extra="gripper")
    assert _diagnose(env, bag, d / "pred_bag") == 0
    mapped = bag_from_log(d / "run_mcap", "mcap", env["t"], env["q"], env["tau"],
                          names=[f"arm_{j}" for j in range(1, 7)])
    assert _diagnose(env, mapped, d / "pred_map", "--topic", "/joint_states", "--joint-names",
                     ",".join(f"arm_{j}={j}" for j in range(1, 7))) == 0
    printed = capsys.readouterr().out
    assert printed.count("ANHVSO: normal") == 3
    a = pq.read_table(d / "pred_csv" / "predictions.parquet")
    assert a.num_rows == len(range(100, 600 - WINDOW + 1, 2))
    for out in ("pred_bag", "pred_map"):
        b = pq.read_table(d / out / "predictions.parquet")
        assert b.column_names == a.column_names
        for name in a.column_names:
            assert b.column(name).equals(a.column(name)), (out, name)
    meta, = [read_table(d / "pred_bag" / "predictions.parquet")[1]]
    assert '"topic": "/joint_states"' in meta["robofdc.input_bag"]
    assert f'"t0_ns": {T0}' in meta["robofdc.input_bag"]


def test_command_line_refusals_one_line_exit_2_nothing_written(env, capsys):
    d = env["dir"]
    keep = np.ones(env["t"].size, dtype=bool)
    keep[200:230] = False
    gap = bag_from_log(d / "gap_bag", "mcap", env["t"][keep], env["q"][keep],
                       env["tau"][keep])
    cases = [
        ((gap,), "--input: expected no gap between messages longer than one window"),
        ((gap, "--topic", "/other"), "--topic: expected a sensor_msgs/msg/JointState topic"),
        ((gap, "--joint-names", "a=1"), "--joint-names: expected a bag joint for every"),
        ((env["csv"], "--topic", "/joint_states"), "--topic: expected a ROS bag --input"),
        ((env["csv"], "--joint-names", "a=1"), "--joint-names: expected a ROS bag --input"),
    ]
    for k, (args, words) in enumerate(cases):
        out = d / f"refused{k}"
        rc = _diagnose(env, *args[:1], out, *args[1:])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1, err
        assert err.startswith(f"robofdc: error: {words}"), err
        assert not out.exists()
    for flag in ("--topic", "--joint-names"):
        rc = main(["diagnose", flag, "x", "--out", str(d / "never")])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith(f"robofdc: error: {flag}: expected only with "
                                          "--load-model"), err
        assert not (d / "never").exists()
