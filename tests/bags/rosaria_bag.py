#!/usr/bin/env python3
"""RosAria bags for p3d's tests, written and read with the `rosbags` package (pure Python).

  rosaria_bag.py write DATA.json OUT --format ros1|mcap [--compression none|bz2|lz4]
      DATA.json (from tests/bags_import.rs): {"frames": [{"t_ns", "pose": [x, y, yaw],
      "points": [[x, y, z] x 16], "front": [bool], "rear": [bool]}]}; each frame becomes
      /RosAria/pose (nav_msgs/Odometry), /RosAria/sonar (sensor_msgs/PointCloud) and
      /RosAria/bumper_state (rosaria/BumperState) as RosAria publishes them, in that order,
      1 us apart. For mcap, OUT is a rosbag2 folder; the .mcap file's path is printed.
  rosaria_bag.py read BAG.mcap
      Reads every message of an MCAP bag (p3d export's) with rosbags' own deserialiser and
      prints one JSON object: message count per topic and type, and the poses.
"""
import json
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

BUMPER_STATE = """
std_msgs/Header header
bool[] front_bumpers
bool[] rear_bumpers
"""


def typestore(store):
    ts = get_typestore(store)
    ts.register(get_types_from_msg(BUMPER_STATE, "rosaria/msg/BumperState"))
    return ts


def messages(ts, frame):
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    t = frame["t_ns"]
    stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
    hdr = lambda fid: Header(seq=0, stamp=stamp, frame_id=fid) if "seq" in Header.__dataclass_fields__ else Header(stamp=stamp, frame_id=fid)
    g = ts.types
    x, y, yaw = frame["pose"]
    import math
    q = g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    import numpy as np
    cov = np.zeros(36, dtype=np.float64)
    odom = g["nav_msgs/msg/Odometry"](
        header=hdr("odom"),
        child_frame_id="base_link",
        pose=g["geometry_msgs/msg/PoseWithCovariance"](
            pose=g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=q),
            covariance=cov,
        ),
        twist=g["geometry_msgs/msg/TwistWithCovariance"](
            twist=g["geometry_msgs/msg/Twist"](
                linear=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            ),
            covariance=cov.copy(),
        ),
    )
    P32 = g["geometry_msgs/msg/Point32"]
    cloud = g["sensor_msgs/msg/PointCloud"](
        header=hdr("sonar_frame"),
        points=[P32(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in frame["points"]],
        channels=[],
    )
    bump = g["rosaria/msg/BumperState"](
        header=hdr("bumpers_frame"),
        front_bumpers=np.array(frame["front"], dtype=np.bool_),
        rear_bumpers=np.array(frame["rear"], dtype=np.bool_),
    )
    return [
        ("/RosAria/pose", "nav_msgs/msg/Odometry", t, odom),
        ("/RosAria/sonar", "sensor_msgs/msg/PointCloud", t + 1000, cloud),
        ("/RosAria/bumper_state", "rosaria/msg/BumperState", t + 2000, bump),
    ]


def write(data_path, out, fmt, compression):
    frames = json.loads(Path(data_path).read_text())["frames"]
    if fmt == "ros1":
        from rosbags.rosbag1 import Writer

        ts = typestore(Stores.ROS1_NOETIC)
        w = Writer(out)
        if compression != "none":
            w.set_compression(Writer.CompressionFormat[compression.upper()])
        with w:
            conns = {}
            for f in frames:
                for topic, ty, t, msg in messages(ts, f):
                    if topic not in conns:
                        conns[topic] = w.add_connection(topic, ty, typestore=ts)
                    w.write(conns[topic], t, ts.serialize_ros1(msg, ty))
        print(out)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        ts = typestore(Stores.ROS2_JAZZY)
        with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            for f in frames:
                for topic, ty, t, msg in messages(ts, f):
                    if topic not in conns:
                        conns[topic] = w.add_connection(topic, ty, typestore=ts)
                    w.write(conns[topic], t, ts.serialize_cdr(msg, ty))
        print(next(Path(out).glob("*.mcap")))


def read(path):
    from rosbags.highlevel import AnyReader

    ts = typestore(Stores.ROS2_JAZZY)
    counts = {}
    poses = []
    with AnyReader([Path(path)], default_typestore=ts) as r:
        for conn, t, raw in r.messages():
            msg = r.deserialize(raw, conn.msgtype)
            key = f"{conn.topic} {conn.msgtype}"
            counts[key] = counts.get(key, 0) + 1
            if conn.msgtype == "nav_msgs/msg/Odometry":
                p = msg.pose.pose.position
                poses.append([t, p.x, p.y])
    print(json.dumps({"counts": counts, "poses": poses}))


def main(argv):
    if len(argv) >= 2 and argv[0] == "write":
        fmt = argv[argv.index("--format") + 1] if "--format" in argv else "ros1"
        comp = argv[argv.index("--compression") + 1] if "--compression" in argv else "none"
        write(argv[1], argv[2], fmt, comp)
    elif len(argv) == 2 and argv[0] == "read":
        read(argv[1])
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
