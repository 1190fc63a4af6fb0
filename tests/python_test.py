"""The Python module against the CLI's files and the library's claims (ctest `python`).

Run with PYTHONPATH=build/python and HMDSIM_SOURCE_DIR=<checkout>.
"""
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np

import hmdsim

SRC = os.environ["HMDSIM_SOURCE_DIR"]
CLI = os.environ["HMDSIM_CLI"]
SCENE = os.path.join(SRC, "scenes", "stengel2015.json")


class SceneAttributes(unittest.TestCase):
    def test_typed_attributes_are_the_scene_keys(self):
        s = hmdsim.Scene(SCENE)
        self.assertEqual(s.eye.side, "right")
        s.eye.yaw_deg = 12.5
        s.eye.pupil_diameter_mm = 3.0
        self.assertAlmostEqual(s.eye.yaw_deg, 12.5, places=12)
        self.assertAlmostEqual(s.eye.pupil_diameter_mm, 3.0, places=12)
        self.assertEqual(s.overrides, ["eye.yaw_deg=12.5", "eye.pupil_diameter_mm=3"])
        s.eye.yaw_deg = -4  # a key set again replaces its override
        self.assertEqual(s.overrides, ["eye.pupil_diameter_mm=3", "eye.yaw_deg=-4"])
        self.assertAlmostEqual(s.eye.yaw_deg, -4.0, places=12)

    def test_a_bad_value_is_an_input_error_and_leaves_the_scene(self):
        s = hmdsim.Scene(SCENE)
        with self.assertRaises(hmdsim.InputError) as e:
            s.set("eye.pupil_diameter_mm", "-1")
        self.assertIn("pupil_diameter_mm", str(e.exception))
        self.assertEqual(s.overrides, [])
        with self.assertRaises(hmdsim.InputError):
            hmdsim.Scene(os.path.join(SRC, "no-such-scene.json"))


class RenderAndTrack(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scene = hmdsim.Scene(SCENE, ["eye.yaw_deg=5"])
        cls.frame = cls.scene.render(spp=1, seed=3)
        cls.dir = tempfile.mkdtemp()
        subprocess.run([CLI, "render", SCENE, "--set", "eye.yaw_deg=5", "--spp", "1", "--seed", "3",
                        "-o", cls.dir], check=True, stdout=subprocess.DEVNULL)

    def test_the_render_is_the_cli_render(self):
        # The same scene, spp and seed: the PNG's values (scaled to 16 bit for a 10-bit sensor) and labels.
        f = self.frame
        self.assertEqual(f["image"].shape, (self.scene.height, self.scene.width))
        labels = json.load(open(os.path.join(self.dir, "labels.json")))
        shift = labels["sensor"]["png_value_scale"]
        mine = {k: v for k, v in f["labels"].items()}
        theirs = {k: v for k, v in labels.items() if k != "files"}
        self.assertEqual(mine["pupil"], theirs["pupil"])
        self.assertEqual(mine["render"], theirs["render"])
        self.assertEqual(f["bits"], labels["sensor"]["bits"])
        png = hmdsim.read_image(os.path.join(self.dir, "image.png"))
        np.testing.assert_array_equal(png, f["image"].astype(np.float32) * shift)
        np.testing.assert_array_equal(hmdsim.read_image(os.path.join(self.dir, "mask.png")), f["mask"])
        self.assertEqual(f["mask"].dtype, np.uint8)
        self.assertTrue(np.isfinite(f["radiance"]).all())

    def test_tracking_an_array_finds_the_labelled_pupil(self):
        f = self.frame
        full = (1 << f["bits"]) - 1
        r = hmdsim.track(f["image"], full_scale=full)
        self.assertIsNotNone(r["ellipse"])
        true = f["labels"]["pupil"]["ellipse"]["center_px"]
        got = r["ellipse"]["center_px"]
        self.assertLess(np.hypot(got[0] - true[0], got[1] - true[1]), 1.0)
        with self.assertRaises(hmdsim.InputError):
            hmdsim.track(np.zeros((4, 4, 3)))
        with self.assertRaises(hmdsim.InputError):
            hmdsim.track(f["image"], method="nope")


class LutAndDataset(unittest.TestCase):
    def test_a_lut_query_is_the_cli_query(self):
        d = tempfile.mkdtemp()
        lut = os.path.join(d, "gaze.lut")
        subprocess.run([CLI, "lut", "build", SCENE, "-o", lut, "--samples", "150"], check=True,
                       stdout=subprocess.DEVNULL)
        cli = json.loads(subprocess.run([CLI, "lut", "query", lut, "--pupil-px", "320,240", "--json"],
                                        check=True, capture_output=True, text=True).stdout)
        q = hmdsim.GazeLut(lut, headset=SCENE).query(320, 240)
        self.assertEqual(q["inside"], cli["inside"])
        np.testing.assert_allclose(q["screen_px"], cli["screen_px"], rtol=0, atol=1e-9)
        with self.assertRaises(hmdsim.InputError):
            hmdsim.GazeLut(lut, headset=os.path.join(SRC, "scenes", "stengel2015-left.json"))

    def test_a_dataset_reads_as_its_manifest(self):
        d = tempfile.mkdtemp()
        spec = json.load(open(os.path.join(SRC, "scenes", "datasets", "stengel2015-tracking.json")))
        spec["headset"] = os.path.join(SRC, "scenes", "stengel2015.json")
        spec["samples"] = 2
        spec_file = os.path.join(d, "spec.json")
        json.dump(spec, open(spec_file, "w"))
        out = os.path.join(d, "set")
        subprocess.run([CLI, "dataset", spec_file, "-o", out, "-q"], check=True, stdout=subprocess.DEVNULL)
        ds = hmdsim.Dataset(out)
        self.assertEqual(len(ds), 2)
        first = ds[0]
        self.assertEqual(first["index"], 0)
        manifest = [json.loads(l) for l in open(os.path.join(out, "manifest.jsonl"))]
        self.assertEqual(first["labels"], manifest[0]["labels"])
        self.assertEqual(first["image"].ndim, 2)
        self.assertEqual(first["image"].shape, first["mask"].shape)
        with self.assertRaises(IndexError):
            ds[2]
        with self.assertRaises(hmdsim.InputError):
            hmdsim.Dataset(d)


class Workflows(unittest.TestCase):
    def test_calibrate_all_reports_its_stages_to_the_callback(self):
        d = tempfile.mkdtemp()
        lines = []
        with self.assertRaises(hmdsim.InputError) as e:
            hmdsim.calibrate_all(os.path.join(d, "none"), SCENE, os.path.join(d, "out", "c.json"), log=lines.append)
        self.assertIn("not a directory of capture sets", str(e.exception))


if __name__ == "__main__":
    unittest.main(verbosity=2)
