"""``palpate import-bag`` on bags written in the test with rosbags."""

import numpy as np
import pytest
from rosbags.rosbag2 import Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from palpate.app.cli.main import main
from palpate.io import read_run

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types


def wrench_msg(ns, w):
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="base")
    V = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/WrenchStamped"](
        header=header, wrench=T["geometry_msgs/msg/Wrench"](force=V(x=w[0], y=w[1], z=w[2]),
                                                             torque=V(x=w[3], y=w[4], z=w[5])))


def array_msg(p):
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.asarray(p, dtype=np.float64))


def write_bag(path, wrenches, pressures, *, three=False, extra_wrench_first=1):
    """Pressures at 0, 10, 20 ms ...; wrench i at 10 i + 5 ms (a first one before any pressure)."""
    with Writer(path, version=9) as w:
        cw = w.add_connection("/netft/data", "geometry_msgs/msg/WrenchStamped", typestore=STORE)
        if three:
            cps = [w.add_connection(f"/p{k + 1}", "std_msgs/msg/Float64", typestore=STORE) for k in range(3)]
        else:
            cp = w.add_connection("/pressures", "std_msgs/msg/Float64MultiArray", typestore=STORE)
        base = 1_700_000_000 * 10**9
        for j in range(extra_wrench_first):
            w.write(cw, base - 1000 + j, STORE.serialize_cdr(wrench_msg(base - 1000 + j, wrenches[0]),
                                                             "geometry_msgs/msg/WrenchStamped"))
        for i, (wr, p) in enumerate(zip(wrenches, pressures)):
            ts = base + i * 10_000_000
            if three:
                for k in range(3):
                    w.write(cps[k], ts, STORE.serialize_cdr(T["std_msgs/msg/Float64"](data=float(p[k])),
                                                            "std_msgs/msg/Float64"))
            else:
                w.write(cp, ts, STORE.serialize_cdr(array_msg(p), "std_msgs/msg/Float64MultiArray"))
            tw = ts + 5_000_000
            w.write(cw, tw, STORE.serialize_cdr(wrench_msg(tw, wr), "geometry_msgs/msg/WrenchStamped"))


@pytest.mark.parametrize("three", [False, True])
def test_bag_to_run_file(tmp_path, three, capsys):
    rng = np.random.default_rng(0)
    W = rng.normal(size=(20, 6))
    P = rng.uniform(0, 50, size=(20, 3))  # kPa
    write_bag(tmp_path / "bag", W, P, three=three)
    args = ["import-bag", str(tmp_path / "bag"), "-o", str(tmp_path / "run.csv"), "--pressure-unit", "kPa"]
    args += ["--pressure-topics", "/p1", "/p2", "/p3"] if three else []
    assert main(args) == 0
    assert "1 wrench message(s) before the first pressures not written" in capsys.readouterr().out
    run = read_run(tmp_path / "run.csv")
    np.testing.assert_array_equal(run.base_wrench, W)
    np.testing.assert_allclose(run.pressures, P * 1e3, rtol=1e-15)
    np.testing.assert_allclose(run.t, np.arange(20) * 0.01, atol=1e-12)
    np.testing.assert_allclose(run.numeric("pressure_age"), 0.005, atol=1e-12)


def test_missing_topic_lists_the_bags_topics(tmp_path, capsys):
    write_bag(tmp_path / "bag", np.zeros((2, 6)), np.zeros((2, 3)))
    assert main(["import-bag", str(tmp_path / "bag"), "-o", str(tmp_path / "r.csv"),
                 "--wrench-topic", "/ft"]) == 1
    err = capsys.readouterr().err
    assert "no topic '/ft'" in err and "/netft/data [geometry_msgs/msg/WrenchStamped]" in err
    assert "/pressures [std_msgs/msg/Float64MultiArray]" in err
    assert main(["import-bag", str(tmp_path / "bag"), "-o", str(tmp_path / "r.csv"),
                 "--pressure-topic", "/netft/data"]) == 1
    assert "is geometry_msgs/msg/WrenchStamped, expected std_msgs/msg/Float64MultiArray" in capsys.readouterr().err
    assert not (tmp_path / "r.csv").exists()


def test_not_a_bag(tmp_path, capsys):
    (tmp_path / "nobag").mkdir()
    assert main(["import-bag", str(tmp_path / "nobag"), "-o", str(tmp_path / "r.csv")]) == 1
    assert "not a readable ROS 2 bag" in capsys.readouterr().err
