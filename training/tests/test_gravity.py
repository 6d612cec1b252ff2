"""Python gravity alignment: the conventions core/gravity.h documents.

The pixel-level agreement with the C++ implementation is checked in C++
(core/mono_encoder_test.cc) against the aligned images and masks that
export_mono.py writes next to the model with this module.
"""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import numpy as np

from floc_train import gravity


def gravity_from_roll_pitch(roll, pitch):
    # core::GravityFromRollPitch
    return np.array([math.sin(roll) * math.cos(pitch), math.cos(roll) * math.cos(pitch),
                     -math.sin(pitch)])


class GravityTest(unittest.TestCase):
    def test_roll_pitch_round_trip_and_upright(self):
        for roll, pitch in ((0.0, 0.0), (0.1, -0.2), (-0.3, 0.25), (0.5, 0.05)):
            g = gravity_from_roll_pitch(roll, pitch)
            r, p = gravity.roll_pitch_from_gravity(g * 1.03)   # any positive length
            self.assertAlmostEqual(r, roll, places=12)
            self.assertAlmostEqual(p, pitch, places=12)
            up = gravity.upright_from_camera(g) @ g
            np.testing.assert_allclose(up, [0, 1, 0], atol=1e-12)

    def test_upright_camera_is_the_identity_warp(self):
        img = (np.arange(48 * 64 * 3) % 251).astype(np.uint8).reshape(48, 64, 3)
        out, mask = gravity.gravity_align(img, 50, 50, 32, 24, [0, 1, 0])
        np.testing.assert_array_equal(out, img)
        self.assertTrue(np.all(mask == 255))

    def test_tilt_masks_the_unseen_border(self):
        img = np.full((48, 64, 3), 200, np.uint8)
        out, mask = gravity.gravity_align(img, 50, 50, 32, 24, gravity_from_roll_pitch(0.2, 0.1))
        self.assertTrue(0.5 < (mask > 0).mean() < 0.99)
        # Unseen pixels are black, except a one-pixel seam where bilinear
        # sampling still reaches the image but the nearest-neighbour mask does not.
        self.assertGreater((out[mask == 0] == 0).all(axis=1).mean(), 0.8)
        self.assertTrue(np.all(out[mask == 255] > 0))

    def test_ray_channels_follow_the_camera(self):
        ch = gravity.ray_channels(100, 100, 80, 60, 160, 120, 80, 60)
        self.assertEqual(ch.shape, (2, 60, 80))
        # Output pixel j's centre maps to u = (j + 0.5) * 2 in the camera.
        self.assertAlmostEqual(float(ch[0, 0, 0]), (1.0 - 80) / 100, places=6)
        self.assertAlmostEqual(float(ch[1, -1, 0]), (119.0 - 60) / 100, places=6)
        np.testing.assert_allclose(ch[0, :, 40], 0.01, atol=1e-6)


if __name__ == "__main__":
    unittest.main()
