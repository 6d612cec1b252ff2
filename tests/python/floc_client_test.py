#!/usr/bin/python3
"""Drives one floc session from Python (Debian's python3-grpcio) to prove the
API works from another language: health check, floorplan upload (client
streaming, ROS map), session creation, a bidirectional Localize stream of
depth frames with gravity and VIO relative poses, and the final error. Then
the shipped client module (sdk/python/floc_client.py) against a second flocd
with mutual TLS and bearer tokens (certificates made by the openssl CLI).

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

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "sdk", "python"))
import floc_client  # noqa: E402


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


def start_flocd(flocd, tmp, name, extra, listen="127.0.0.1:0"):
    """flocd on 'listen' with its own data dir; returns (process, port)."""
    port_file = os.path.join(tmp, name + ".port")
    if os.path.exists(port_file):
        os.remove(port_file)  # a previous server's on this data dir
    server = subprocess.Popen([flocd, "--listen", listen, "--data_dir", os.path.join(tmp, name),
                               "--metrics", "off", "--port_file", port_file, "--log_level", "warn",
                               "--shutdown_grace_s", "1"] + extra)
    for _ in range(200):
        if os.path.exists(port_file) and open(port_file).read().strip():
            return server, open(port_file).read().strip()
        if server.poll() is not None:
            raise RuntimeError("flocd exited early")
        time.sleep(0.05)
    raise RuntimeError("flocd did not write its port")


def stop(server):
    if server is not None and server.poll() is None:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()


def make_certificates(d):
    """A CA, a server certificate for localhost / 127.0.0.1 and a client
    certificate, all signed by the CA."""
    script = (
        "set -e; cd '%s'; "
        "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=floc-py-ca -keyout ca.key -out ca.pem; "
        "openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key -out server.csr; "
        "printf 'subjectAltName=IP:127.0.0.1,DNS:localhost' > san.ext; "
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 "
        "-extfile san.ext -out server.pem; "
        "openssl req -newkey rsa:2048 -nodes -subj /CN=floc-py-client -keyout client.key -out client.csr; "
        "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out client.pem"
    ) % d
    subprocess.run(["bash", "-c", script], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def check_tls_and_tokens(flocd, tmp, fa, fa_grpc):
    """floc_client.connect against a flocd that requires mutual TLS and tokens."""
    import hashlib
    d = os.path.join(tmp, "tls")
    os.makedirs(d)
    make_certificates(d)
    admin_token, read_token = "py-admin-secret", "py-read-secret"
    with open(os.path.join(d, "tokens"), "w") as f:
        f.write("%s ops admin\n" % hashlib.sha256(admin_token.encode()).hexdigest())
        f.write("%s dash read\n" % hashlib.sha256(read_token.encode()).hexdigest())
    server, port = start_flocd(flocd, tmp, "tls-data", [
        "--tls_cert", d + "/server.pem", "--tls_key", d + "/server.key",
        "--tls_client_ca", d + "/ca.pem", "--token_file", d + "/tokens"])
    address = "localhost:" + port
    mtls = dict(ca_file=d + "/ca.pem", cert_file=d + "/client.pem", key_file=d + "/client.key")
    try:
        # Mutual TLS and a read token: listing works, uploading is refused.
        reader = fa_grpc.FloorplanAdminStub(floc_client.connect(address, token=read_token, **mtls))
        listed = reader.ListFloorplans(fa.ListFloorplansRequest(), timeout=30)
        assert len(listed.floorplans) == 0, listed
        try:
            reader.DeleteFloorplan(fa.DeleteFloorplanRequest(id="x"), timeout=30)
            raise AssertionError("a read token deleted a floorplan")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.PERMISSION_DENIED, e
        # The admin token gets past the role check (NOT_FOUND: no such plan).
        admin = fa_grpc.FloorplanAdminStub(floc_client.connect(address, token=admin_token, **mtls))
        try:
            admin.DeleteFloorplan(fa.DeleteFloorplanRequest(id="x"), timeout=30)
            raise AssertionError("deleted a floorplan that does not exist")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.NOT_FOUND, e
        # No token: UNAUTHENTICATED. No client certificate: the handshake fails.
        anonymous = fa_grpc.FloorplanAdminStub(floc_client.connect(address, **mtls))
        try:
            anonymous.ListFloorplans(fa.ListFloorplansRequest(), timeout=30)
            raise AssertionError("a call without a token was served")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.UNAUTHENTICATED, e
        no_cert = fa_grpc.FloorplanAdminStub(
            floc_client.connect(address, ca_file=d + "/ca.pem", token=read_token))
        try:
            no_cert.ListFloorplans(fa.ListFloorplansRequest(), timeout=10)
            raise AssertionError("mutual TLS served a client without a certificate")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.UNAVAILABLE, e
        for bad in (dict(cert_file=d + "/client.pem"), dict(cert_file="c", key_file="k")):
            try:
                floc_client.connect(address, **bad)
                raise AssertionError("inconsistent TLS options accepted: %s" % bad)
            except ValueError:
                pass
        print("python client over mutual TLS with tokens: OK")
    finally:
        stop(server)


def check_resume(flocd, tmp, server, port, loc, lz, types, frame_at, names, poses, create):
    """floc_client.localize() keeps a walk going while its flocd is killed
    (SIGKILL) and a new one takes its address and data directory (so its
    resume key): one resume, the session id kept, tracking and close to the
    truth at the end. Returns the running server."""
    info = loc.CreateSession(create, timeout=30)
    sid = info.session_id
    switched = []

    def switch_server():
        # kill -9: no drain, no goodbye; the stream just breaks (the CLI's
        # test in resume_test.cc covers the drain).
        server.kill()
        server.wait()
        switched.append(start_flocd(flocd, tmp, "data", [], listen="127.0.0.1:" + port)[0])

    estimates = []

    def frame_then_switch(k):
        # gRPC pulls frames ahead of the answers: switch once 15 are answered
        # (the session is tracking by then, so the token carries its pose).
        if k == 15 and not switched:
            for _ in range(600):
                if len(estimates) >= 15:
                    break
                time.sleep(0.05)
            switch_server()
        return frame_at(k)

    try:
        for est in floc_client.localize(loc, lz, sid, frame_then_switch, len(names), create,
                                        max_resumes=3, timeout=120):
            estimates.append(est)
    except BaseException:
        for s in switched:
            stop(s)
        raise
    assert switched, "the server was never replaced"
    last = estimates[-1]
    truth = poses[len(names) - 1]
    err = math.hypot(last.pose.x_m - truth[0], last.pose.y_m - truth[1])
    resumed = loc.GetSession(lz.GetSessionRequest(session_id=sid), timeout=30)
    print("resume: %d estimates, last seq %d, status %s, error %.2f m, new server holds %d frames" % (
        len(estimates), last.sequence, types.TrackStatus.Name(last.status), err, resumed.frames))
    assert last.sequence == len(names), last
    assert last.status == types.TRACK_STATUS_TRACKING, last
    assert err < 0.3, err
    assert 0 < resumed.frames <= len(names) - 15, resumed  # the new server took over mid-walk
    assert estimates[14].status == types.TRACK_STATUS_TRACKING, estimates[14]
    return switched[0]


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
        server, port = start_flocd(args.flocd, tmp, "data", [])
        channel = floc_client.connect("127.0.0.1:" + port)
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
        create = lz.CreateSessionRequest(
            floorplan_id="py-building", observation_kind=types.OBSERVATION_KIND_DEPTH,
            intrinsics=types.CameraIntrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=int(w), height=int(h)))
        info = loc.CreateSession(create, timeout=deadline)
        sid = info.session_id

        # F3Loc files are mirrored (y and yaw negated) relative to floc's world frame.
        poses = [(x, -y, -yaw) for x, y, yaw in read_table(os.path.join(sdir, "poses.txt"))]
        odo = [(x, -y, -yaw) for x, y, yaw in read_table(os.path.join(sdir, "odometry.txt"))]
        grav = read_table(os.path.join(sdir, "gravity.txt"))
        names = sorted(os.listdir(os.path.join(sdir, "depth")))

        def frame_at(i):
            name = names[i]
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
            return f

        frames_for = frame_at

        def frames():
            for i in range(len(names)):
                yield frame_at(i)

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
        server = check_resume(args.flocd, tmp, server, port, loc, lz, types, frames_for, names,
                              poses, create)
        check_tls_and_tokens(args.flocd, tmp, fa, fa_grpc)
        return 0
    finally:
        stop(server)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
