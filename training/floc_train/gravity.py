"""Gravity alignment, exactly as core/gravity.cc does it in the server.

Frames: camera x right, y down, z forward (OpenCV); 'gravity' is the direction
of gravity (down) in the camera frame. The upright rotation is
R = Rx(pitch) * Rz(roll) with pitch = asin(-g_z), roll = atan2(g_x, g_y);
the image is warped with H = K R K^-1 where K uses OpenCV's pixel-centre
convention (cx - 0.5, cy - 0.5), bilinear for colour, nearest for the mask
(a warped all-255 image). tests: training/tests/test_gravity_parity.py
compares this with the C++ implementation (floc-gravity-align).
"""
import math

import cv2
import numpy as np


def roll_pitch_from_gravity(g):
    g = np.asarray(g, dtype=np.float64)
    g = g / np.linalg.norm(g)
    pitch = math.asin(max(-1.0, min(1.0, -g[2])))
    roll = math.atan2(g[0], g[1])
    return roll, pitch


def upright_from_camera(g):
    roll, pitch = roll_pitch_from_gravity(g)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return rx @ rz


def homography(fx, fy, cx, cy, g):
    k = np.array([[fx, 0, cx - 0.5], [0, fy, cy - 0.5], [0, 0, 1.0]])
    return k @ upright_from_camera(g) @ np.linalg.inv(k)


def gravity_align(image, fx, fy, cx, cy, g):
    """Returns (aligned image, mask uint8 255 = valid), both the input's size."""
    h, w = image.shape[:2]
    hm = homography(fx, fy, cx, cy, g)
    out = cv2.warpPerspective(image, hm, (w, h), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    ones = np.full((h, w), 255, np.uint8)
    mask = cv2.warpPerspective(ones, hm, (w, h), flags=cv2.INTER_NEAREST,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out, mask


def ray_channels(fx, fy, cx, cy, width, height, out_w, out_h):
    """The network's camera channels: x_n = (u - cx) / fx and y_n = (v - cy) / fy at
    the centre of each output pixel, mapped back into the original image (floc's
    corner-origin pixel convention). Returns float32 (2, out_h, out_w)."""
    u = (np.arange(out_w, dtype=np.float64) + 0.5) * (width / out_w)
    v = (np.arange(out_h, dtype=np.float64) + 0.5) * (height / out_h)
    xn = np.broadcast_to(((u - cx) / fx)[None, :], (out_h, out_w))
    yn = np.broadcast_to(((v - cy) / fy)[:, None], (out_h, out_w))
    return np.stack([xn, yn]).astype(np.float32)


def prepare(rgb, fx, fy, cx, cy, g, out_w, out_h):
    """The runtime's preprocessing up to normalisation: align, then resize with
    INTER_AREA. Returns (rgb uint8 (out_h, out_w, 3), mask float32 (out_h, out_w)
    in [0, 1])."""
    aligned, mask = gravity_align(rgb, fx, fy, cx, cy, g)
    small = cv2.resize(aligned, (out_w, out_h), interpolation=cv2.INTER_AREA)
    m = cv2.resize(mask, (out_w, out_h), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    return small, m
