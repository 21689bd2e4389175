#!/usr/bin/env python3
"""Independent check of `p3d sim --ros2` with Python's eclipse-zenoh and rosbags.

Nothing here comes from p3d: the key expressions are built from rosbags' own RIHS01 type
hashes (Stores.ROS2_JAZZY), the payloads are decoded by rosbags' CDR deserialiser, and the
late-joining `map` subscriber is zenoh-ext's advanced subscriber, as rmw_zenoh's
TRANSIENT_LOCAL subscriptions are. Loopback only: p3d listens on 127.0.0.1, this script
connects there; multicast and gossip scouting are off on both sides.

Usage: check_rosbags.py PATH/TO/p3d      (exit 0: passed; prints "N passed, 0 failed")
"""

import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time

import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
DOMAIN = 0
NS = "RosAria"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def key(topic, ros_type):
    pkg, kind, name = ros_type.split("/")
    fq = topic.lstrip("/") if topic.startswith("/") else f"{NS}/{topic}"
    return f"{DOMAIN}/{fq}/{pkg}::{kind}::dds_::{name}_/{TS.hash_rihs01(ros_type)}"


def attachment(seq):
    # rmw_zenoh: i64 sequence number, i64 timestamp (ns), GID length 16, GID.
    return struct.pack("<qqB", seq, time.time_ns(), 16) + bytes([0x42] * 16)


def zenoh_config(listen=None, connect=None):
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen or []))
    c.insert_json5("connect/endpoints", json.dumps(connect or []))
    return c


class Checks:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, ok, what):
        if ok:
            self.passed += 1
            print(f"ok   {what}")
        else:
            self.failed += 1
            print(f"FAIL {what}")


def main():
    p3d = sys.argv[1]
    zport = free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    with tempfile.TemporaryDirectory() as tmp:
        cfg_path = os.path.join(tmp, "zenoh.json5")
        with open(cfg_path, "w") as f:
            json.dump(
                {
                    "mode": "peer",
                    "listen": {"endpoints": [endpoint]},
                    "connect": {"endpoints": []},
                    "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
                },
                f,
            )
        sim = subprocess.Popen(
            [p3d, "sim", "--port", str(free_port()), "--no-odometry-error", "--ros2",
             "--zenoh-config", cfg_path],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )
        try:
            return run(endpoint, sim)
        finally:
            sim.terminate()
            try:
                out, _ = sim.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                sim.kill()
                out, _ = sim.communicate()
            if os.environ.get("P3D_ROS2_VERBOSE"):
                print(out)


def run(endpoint, sim):
    c = Checks()
    session = None
    deadline = time.time() + 30
    latest = {}
    types = {
        "pose": "nav_msgs/msg/Odometry",
        "sonar": "sensor_msgs/msg/PointCloud",
        "/tf": "tf2_msgs/msg/TFMessage",
    }
    while session is None and time.time() < deadline:
        try:
            session = zenoh.open(zenoh_config(connect=[endpoint]))
        except Exception:  # p3d's listener is not up yet
            time.sleep(0.2)
    if session is None:
        print("could not connect to p3d's Zenoh peer")
        return 1
    subs = []
    for topic, t in types.items():
        def cb(sample, topic=topic, t=t):
            latest[topic] = (bytes(sample.payload.to_bytes()), sample.attachment)
        subs.append(session.declare_subscriber(key(topic, t), cb))
    # The node's liveliness token, as ros2 node list finds it.
    tokens = []
    while time.time() < deadline and not any("/NN/" in t for t in tokens):
        tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{DOMAIN}/**") if r.ok]
        time.sleep(0.2)
    c.check(any(t.endswith(f"/NN/%/%/{NS}") for t in tokens), "the node's liveliness token")
    c.check(any(f"/MP/%/%/{NS}/%{NS}%pose/nav_msgs::msg::dds_::Odometry_/"
                f"{TS.hash_rihs01('nav_msgs/msg/Odometry')}/" in t for t in tokens),
            "pose's publisher token with rosbags' type hash")
    while time.time() < deadline and len(latest) < len(types):
        time.sleep(0.1)
    c.check(len(latest) == len(types), f"samples on {sorted(latest)}")
    if len(latest) < len(types):
        return 1
    odom = TS.deserialize_cdr(latest["pose"][0], "nav_msgs/msg/Odometry")
    c.check(odom.header.frame_id == "odom" and odom.child_frame_id == "base_link",
            "Odometry frames odom -> base_link")
    att = latest["pose"][1]
    c.check(att is not None and len(att.to_bytes()) == 33, "rmw_zenoh's 33-byte attachment")
    cloud = TS.deserialize_cdr(latest["sonar"][0], "sensor_msgs/msg/PointCloud")
    c.check(cloud.header.frame_id == "sonar_frame" and len(cloud.points) > 0,
            f"PointCloud of {len(cloud.points)} sonar echoes")
    tf = TS.deserialize_cdr(latest["/tf"][0], "tf2_msgs/msg/TFMessage")
    c.check(tf.transforms[0].header.frame_id == "odom"
            and tf.transforms[0].child_frame_id == "base_link", "TFMessage odom -> base_link")

    # map: published before we came, kept by p3d's cache (TRANSIENT_LOCAL).
    maps = []
    late = zenoh.ext.declare_advanced_subscriber(
        session, key("map", "nav_msgs/msg/OccupancyGrid"),
        lambda s: maps.append(bytes(s.payload.to_bytes())),
        history=zenoh.ext.HistoryConfig(detect_late_publishers=True),
    )
    while time.time() < deadline and not maps:
        time.sleep(0.1)
    c.check(bool(maps), "the latched map reaches a late joiner")
    if maps:
        grid = TS.deserialize_cdr(maps[0], "nav_msgs/msg/OccupancyGrid")
        walls = sum(1 for v in grid.data if v == 100)
        c.check(grid.info.width * grid.info.height == len(grid.data) and walls > 100,
                f"OccupancyGrid {grid.info.width}x{grid.info.height}, {walls} wall cells")
    late.undeclare()

    # A Twist moves the robot.
    x0 = TS.deserialize_cdr(latest["pose"][0], "nav_msgs/msg/Odometry").pose.pose.position.x
    Twist = TS.types["geometry_msgs/msg/Twist"]
    Vector3 = TS.types["geometry_msgs/msg/Vector3"]
    cmd = session.declare_publisher(key("cmd_vel", "geometry_msgs/msg/Twist"))
    msg = Twist(linear=Vector3(x=0.3, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0))
    raw = bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/Twist"))
    for seq in range(1, 16):
        cmd.put(raw, attachment=attachment(seq))
        time.sleep(0.1)
    odom = TS.deserialize_cdr(latest["pose"][0], "nav_msgs/msg/Odometry")
    moved = odom.pose.pose.position.x - x0
    c.check(moved > 0.2 and odom.twist.twist.linear.x > 0.2,
            f"the Twist moved the robot {moved:.3f} m at {odom.twist.twist.linear.x:.2f} m/s")
    cmd.undeclare()
    for s in subs:
        s.undeclare()
    session.close()
    if sim.poll() is not None:
        c.check(False, f"p3d sim still running (exited {sim.returncode})")
    print(f"{c.passed} passed, {c.failed} failed")
    return 0 if c.failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
