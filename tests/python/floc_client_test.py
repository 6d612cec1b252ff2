#!/usr/bin/python3
"""Drives one floc session from Python (Debian's python3-grpcio) to prove the
API works from another language: health check, floorplan upload (client
streaming, ROS map), session creation, a bidirectional Localize stream of
depth frames with gravity and VIO relative poses, and the final error.

Stubs are generated at build time (tests/CMakeLists.txt) with protoc and
grpc_python_plugin into --stubs. The dataset comes from floc-synth (--synth)
and the server is the real flocd binary (--flocd) on 127.0.0.1:0.
"""
import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import grpc
import numpy as np


def upright_from_camera(g):
    """Minimal rotation taking gravity 'g' (camera frame, down) onto +y (core/gravity.h)."""
    g = np.asarray(g, dtype=float)
    g = g / np.linalg.norm(g)
    y = np.array([0.0, 1.0, 0.0])
    v = np.cross(g, y)
    s = np.linalg.norm(v)
    c = float(np.dot(g, y))
    if s < 1e-12:
        return np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / (s * s))


def camera_motion(planar, g_prev, g_curr):
    """T_prev_curr (rotation, translation) whose floor projection is 'planar' (x fwd, y left, yaw)."""
    dx, dy, dyaw = planar
    up, uc = upright_from_camera(g_prev), upright_from_camera(g_curr)
    a = -dyaw  # planar CCW yaw = rotation by -yaw about the upright (down) y axis
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return up.T @ ry @ uc, up.T @ np.array([-dy, 0.0, dx])


def quaternion(r):
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    if w < 1e-6:
        raise ValueError("rotation near 180 degrees")
    return w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)


def relative(a, b):
    """a^-1 * b for planar poses (x, y, yaw)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    yaw = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
    return c * dx + s * dy, -s * dx + c * dy, yaw


def read_table(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith("#"):
                rows.append([float(v) for v in line.split()])
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stubs", required=True)
    ap.add_argument("--flocd", required=True)
    ap.add_argument("--synth", required=True)
    args = ap.parse_args()
    sys.path.insert(0, args.stubs)
    from floc.v1 import floorplan_admin_pb2 as fa
    from floc.v1 import floorplan_admin_pb2_grpc as fa_grpc
    from floc.v1 import localization_pb2 as lz
    from floc.v1 import localization_pb2_grpc as lz_grpc
    from floc.v1 import types_pb2 as types

    tmp = tempfile.mkdtemp(prefix="floc-py-")
    server = None
    try:
        subprocess.run([args.synth, "--out", tmp + "/synth", "--buildings", "1", "--sequences", "1",
                        "--frames", "40", "--style", "apartment", "--seed", "11", "--trajectory", "t",
                        "--format", "f3loc", "--width", "160", "--height", "120", "--hfov", "90",
                        "--min-size", "14", "--max-size", "18", "--threads", "2", "--quiet"],
                       check=True)
        root = tmp + "/synth/f3loc"
        scene = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))[0]
        sdir = os.path.join(root, scene)
        port_file = tmp + "/port"
        server = subprocess.Popen([args.flocd, "--listen", "127.0.0.1:0", "--data_dir", tmp + "/data",
                                   "--metrics", "off", "--port_file", port_file, "--log_level", "warn",
                                   "--shutdown_grace_s", "1"])
        for _ in range(200):
            if os.path.exists(port_file) and open(port_file).read().strip():
                break
            if server.poll() is not None:
                raise RuntimeError("flocd exited early")
            time.sleep(0.05)
        port = open(port_file).read().strip()
        channel = grpc.insecure_channel("127.0.0.1:" + port)
        deadline = 30

        # grpc.health.v1.Health/Check with hand-encoded messages (Debian ships no
        # grpcio-health-checking, and a generated grpc/health package would be
        # shadowed by grpcio's own 'grpc' package): an empty request, and a
        # response whose field 1 (status) is 1 = SERVING.
        check = channel.unary_unary("/grpc.health.v1.Health/Check",
                                    request_serializer=lambda b: b, response_deserializer=lambda b: b)
        resp = check(b"", timeout=deadline)
        assert resp == b"\x08\x01", resp

        # Server reflection: ServerReflectionRequest{list_services: ""} is field 7
        # (tag 0x3a) with an empty string; the reply lists the service names.
        reflect = channel.stream_stream("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                        request_serializer=lambda b: b, response_deserializer=lambda b: b)
        replies = list(reflect(iter([b"\x3a\x00"]), timeout=deadline))
        assert replies and b"floc.v1.Localization" in replies[0] and b"floc.v1.FloorplanAdmin" in replies[0], replies

        admin = fa_grpc.FloorplanAdminStub(channel)
        yaml = open(os.path.join(sdir, "map_ros.yaml"), "rb").read()
        png = open(os.path.join(sdir, "map_ros.png"), "rb").read()

        def upload_messages():
            yield fa.UploadFloorplanRequest(metadata=fa.UploadMetadata(
                id="py-building", display_name="from python", format=fa.FLOORPLAN_FORMAT_ROS_YAML,
                image_bytes=len(png), yaml_bytes=len(yaml)))
            yield fa.UploadFloorplanRequest(chunk=fa.Chunk(part=fa.UPLOAD_PART_ROS_YAML, offset=0, data=yaml))
            step = 32 * 1024
            for off in range(0, len(png), step):
                yield fa.UploadFloorplanRequest(chunk=fa.Chunk(part=fa.UPLOAD_PART_IMAGE, offset=off,
                                                               data=png[off:off + step]))

        up = admin.UploadFloorplan(upload_messages(), timeout=deadline)
        assert len(up.floorplan.version) == 64, up
        print("uploaded", up.floorplan.id, up.floorplan.version[:12],
              "%.1f x %.1f m" % (up.floorplan.width_m, up.floorplan.height_m))

        # A bad request gets its documented code.
        try:
            admin.GetFloorplan(fa.GetFloorplanRequest(id="missing"), timeout=deadline)
            raise AssertionError("expected NOT_FOUND")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.NOT_FOUND, e

        fx, fy, cx, cy, w, h = read_table(os.path.join(sdir, "intrinsics.txt"))[0]
        loc = lz_grpc.LocalizationStub(channel)
        info = loc.CreateSession(lz.CreateSessionRequest(
            floorplan_id="py-building", observation_kind=types.OBSERVATION_KIND_DEPTH,
            intrinsics=types.CameraIntrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=int(w), height=int(h))),
            timeout=deadline)
        sid = info.session_id

        # F3Loc files are mirrored (y and yaw negated) relative to floc's world frame.
        poses = [(x, -y, -yaw) for x, y, yaw in read_table(os.path.join(sdir, "poses.txt"))]
        odo = [(x, -y, -yaw) for x, y, yaw in read_table(os.path.join(sdir, "odometry.txt"))]
        grav = read_table(os.path.join(sdir, "gravity.txt"))
        names = sorted(os.listdir(os.path.join(sdir, "depth")))

        def frames():
            for i, name in enumerate(names):
                f = lz.Frame(session_id=sid, sequence=i + 1, timestamp_s=i * 0.1,
                             gravity=types.Vector3(x=grav[i][0], y=grav[i][1], z=grav[i][2]),
                             depth=lz.DepthImage(encoding=lz.DepthImage.ENCODING_PNG16_MM,
                                                 data=open(os.path.join(sdir, "depth", name), "rb").read()))
                if i > 0:
                    r, t = camera_motion(relative(odo[i - 1], odo[i]), grav[i - 1], grav[i])
                    qw, qx, qy, qz = quaternion(r)
                    f.relative_pose.CopyFrom(types.Pose3(
                        translation_m=types.Vector3(x=t[0], y=t[1], z=t[2]),
                        rotation=types.Quaternion(w=qw, x=qx, y=qy, z=qz)))
                yield f

        last = None
        for est in loc.Localize(frames(), metadata=(("x-floc-session", sid),), timeout=120):
            last = est
        truth = poses[len(names) - 1]
        err = math.hypot(last.pose.x_m - truth[0], last.pose.y_m - truth[1])
        print("frames %d, final status %s, error %.2f m, model %s" % (
            last.sequence, types.TrackStatus.Name(last.status), err, last.model_version))
        assert last.sequence == len(names)
        assert last.status == types.TRACK_STATUS_TRACKING, last
        assert err < 0.5, err
        got = loc.GetSession(lz.GetSessionRequest(session_id=sid), timeout=deadline)
        assert got.frames == len(names)
        loc.CloseSession(lz.CloseSessionRequest(session_id=sid), timeout=deadline)
        print("python client: OK")
        return 0
    finally:
        if server is not None and server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                server.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
