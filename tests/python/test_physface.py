"""The Python API against the command line: same equilibria, same pixels, same errors; arrays without
copies, the GIL released during solves, and a stepping loop that does not leak.

Run by CTest (tests/CMakeLists.txt) with PYTHONPATH=build/python and PHYSFACE_BINARY set."""
import os
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np

import physface

BINARY = os.environ.get("PHYSFACE_BINARY", "physface")
SOURCE = os.environ.get("PHYSFACE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))

_face = None


def face():
    """The default face, loaded once per process."""
    global _face
    if _face is None:
        _face = physface.load_scene()
    return _face


def cli(*args):
    r = subprocess.run([BINARY, *args], capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr


def read_obj_vertices(path):
    with open(path) as f:
        rows = [line.split()[1:4] for line in f if line.startswith("v ")]
    return np.array(rows, dtype=np.float64)


class EquilibriumTest(unittest.TestCase):
    def test_equals_the_command_lines_mesh(self):
        f = face()
        with tempfile.TemporaryDirectory() as d:
            for args, controls in [
                (["--expression", "happiness"], f.controls(expression="happiness")),
                (["--au", "12:0.5", "--au", "4", "--jaw", "3"], f.controls(au={12: 0.5, 4: 1.0}, jaw=3)),
                (["--muscle", "zygomatic_major_left=0.7"], f.controls(muscles={"zygomatic_major_left": 0.7})),
            ]:
                code, out = cli("equilibrium", *args, "-o", d + "/x.obj")
                self.assertEqual(code, 0, out)
                expected = read_obj_vertices(d + "/x.obj")
                x = f.equilibrium(controls)
                self.assertEqual(x.shape, (f.n_vertices, 3))
                self.assertEqual(x.dtype, np.float64)
                # the OBJ carries 17 significant digits: the same doubles, the same solve
                self.assertLess(np.abs(x - expected).max(), 1e-12, args)
                self.assertGreater(np.abs(x - read_obj_vertices(SOURCE + "/assets/faces/mediapipe_canonical_face_model_open.obj")).max(), 0.1)

    def test_solvers_agree_and_arrays_are_not_copied(self):
        f = face()
        c = f.controls(expression="anger")
        a = f.equilibrium(c, solver="static")
        b = f.equilibrium(c, solver="dynamic")
        # two solvers, one equilibrium: the dynamic relaxation stops at its tolerances (measured 0.014 cm)
        gap = physface.compare(a, b)["max"]
        self.assertGreater(gap, 0)
        self.assertLess(gap, 0.03)
        self.assertIsNotNone(a.base)  # a view of the C++ matrix, owned by a capsule
        self.assertFalse(a.flags["OWNDATA"])
        self.assertTrue(a.flags["C_CONTIGUOUS"])
        tri = f.triangles
        self.assertEqual(tri.shape[1], 3)
        self.assertEqual(tri.max(), f.n_vertices - 1)

    def test_the_gil_is_released_while_solving(self):
        f = face()
        c = f.controls(expression="surprise")
        done = threading.Event()
        worker = threading.Thread(target=lambda: (f.equilibrium(c), done.set()))
        gaps, last = [], time.perf_counter()
        worker.start()
        while not done.is_set():
            time.sleep(0.002)
            now = time.perf_counter()
            gaps.append(now - last)
            last = now
        worker.join()
        # the solve takes 0.3-1 s; holding the GIL it would stall this loop for all of it
        self.assertGreater(len(gaps), 20)
        self.assertLess(max(gaps), 0.1)

    def test_controls_sum_and_saturate_like_the_command_line(self):
        f = face()
        names = [m["name"] for m in f.muscles()]
        c = f.controls(au={12: 1.0}, muscles={"zygomatic_major_left": 0.8})
        k = names.index("zygomatic_major_left")
        self.assertEqual(c.contractions[k], 1.0)  # 0.5 from AU12 + 0.8, saturated
        self.assertEqual(c.contractions[names.index("zygomatic_major_right")], 0.5)
        aus = {a["id"]: a for a in f.action_units()}
        self.assertEqual(aus[26]["jaw_deg"], f.controls(au=26).jaw)
        self.assertEqual(len(f.expressions()), 6)


class RenderTest(unittest.TestCase):
    def test_pixels_equal_the_command_lines_png(self):
        f = face()
        with tempfile.TemporaryDirectory() as d:
            code, out = cli("render", "--expression", "surprise", "--view", "oblique", "--size", "96x80", "-o", d + "/s.png")
            self.assertEqual(code, 0, out)
            expected = physface.read_png(d + "/s.png")
            img = f.render(f.controls(expression="surprise"), view="oblique", size="96x80")
            self.assertEqual(img.shape, (80, 96, 3))
            self.assertEqual(img.dtype, np.uint8)
            self.assertTrue(np.array_equal(img, expected))
            physface.write_png(d + "/back.png", img)
            self.assertTrue(np.array_equal(physface.read_png(d + "/back.png"), img))
        relaxed = f.render(f.controls(), view="oblique", size="96x80")
        self.assertGreater(np.abs(relaxed.astype(int) - img.astype(int)).sum(), 1000)


class BadInputTest(unittest.TestCase):
    def assert_input_error(self, says, fn, *args, **kwargs):
        with self.assertRaises(physface.InputError) as e:
            fn(*args, **kwargs)
        self.assertIn(says, str(e.exception))
        self.assertIsInstance(e.exception, ValueError)

    def test_bad_input_raises_with_the_command_lines_message(self):
        f = face()
        code, out = cli("render", "--expression", "joy", "-o", "/tmp/never.png")
        self.assertEqual(code, 2)
        self.assert_input_error("unknown expression 'joy'", f.controls, expression="joy")
        self.assertIn("unknown expression 'joy'", out)
        self.assert_input_error("no such scene file", physface.load_scene, "/nonexistent/scene.toml")
        self.assert_input_error("sim.dt", physface.load_scene, None, ["sim.dt=-1.0"])
        self.assert_input_error("zygomatic_major_left", f.controls, muscles={"zygomatic_major_left": 1.5})
        self.assert_input_error("did you mean", f.controls, muscles={"zygomatic_major_lef": 0.5})
        self.assert_input_error("AU 28", f.controls, au=28)
        self.assert_input_error("finite", f.controls, jaw=float("nan"))
        self.assert_input_error("expected static, newton or dynamic", f.equilibrium, f.controls(), solver="fast")
        self.assert_input_error("--size", f.render, f.controls(), size="huge")
        self.assert_input_error("(N, 3)", physface.compare, np.zeros((4, 2)), np.zeros((4, 2)))
        self.assert_input_error("vertices", physface.compare, np.zeros((4, 3)), np.zeros((5, 3)))
        self.assert_input_error("cannot read image", physface.read_png, "/nonexistent.png")
        self.assert_input_error("(H, W, 3)", physface.write_png, "/tmp/x.png", np.zeros((4, 4)))

    def test_divergence_raises_solve_error_and_resets(self):
        f = physface.load_scene(overrides=["sim.dt=5.0"])
        f.set_controls(f.controls(expression="surprise"))
        with self.assertRaises(physface.SolveError) as e:
            f.step(1000)
        self.assertIn("diverged", str(e.exception))
        self.assertEqual(f.state["t"], 0.0)
        self.assertTrue(np.isfinite(f.state["positions"]).all())


class SteppingTest(unittest.TestCase):
    def test_stepping_moves_toward_the_equilibrium(self):
        f = physface.load_scene()
        c = f.controls(expression="happiness")
        target = f.equilibrium(c)
        f.set_controls(c)
        rest = f.state["surface"]
        f.step(2000)
        s = f.state
        self.assertAlmostEqual(s["t"], 2000 * 0.02, places=9)
        self.assertEqual(s["positions"].shape[1], 3)
        self.assertLess(physface.compare(s["surface"], target)["rms"], 0.3 * physface.compare(rest, target)["rms"])
        f.reset()
        self.assertEqual(f.state["t"], 0.0)


class MemoryTest(unittest.TestCase):
    def test_a_hundred_frame_loop_does_not_leak(self):
        f = face()
        f.set_controls(f.controls(expression="fear"))

        def rss():
            with open("/proc/self/statm") as s:
                return int(s.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

        def frame():
            f.set_controls(f.controls(expression="fear", au={12: 0.2}))
            f.step(5)
            img = f.draw(size="64x64")
            s = f.state
            return img.sum() + s["surface"].sum()

        for _ in range(20):  # warm: the GL context, the allocator's pools
            frame()
        before = rss()
        for _ in range(100):
            frame()
        after = rss()
        self.assertLess(after, before * 1.05, f"RSS {before} -> {after}")
        # and in bytes: a frame's three state arrays alone are 90 kB, 9 MB over the loop if kept
        self.assertLess(after - before, 4 << 20, f"RSS {before} -> {after}")


class AnalyzeTest(unittest.TestCase):
    def test_estimates_equal_the_command_lines_and_arrays_equal_paths(self):
        with tempfile.TemporaryDirectory() as d:
            code, out = cli("synth-video", "--expression", "happiness", "--frames", "8", "-o", d + "/seq")
            self.assertEqual(code, 0, out)
            cache = d + "/response.json"
            code, out = cli("analyze", d + "/seq", "--auto-init", "--no-panels", "--response", cache, "-o", d + "/ana")
            self.assertEqual(code, 0, out)
            with open(d + "/ana/contractions_model.csv") as f:
                header = f.readline().strip().split(",")
                table = np.array([[float(v) for v in line.strip().split(",")] for line in f])
            r = physface.analyze(d + "/seq", response=cache)  # the command's cached response: no settles
            names = r["parameters"]
            self.assertEqual(header[1:1 + len(names)], names)
            self.assertEqual(r["model"].shape, (8, len(names)))
            self.assertLess(np.abs(r["model"] - table[:, 1:1 + len(names)]).max(), 1e-5)
            self.assertEqual(r["features"], "make-up contours")
            # the smile is found: the zygomatic majors move, frame 0 is the calibration
            zyg = names.index("zygomatic_major_left")
            self.assertEqual(r["model"][0].max(), 0.0)
            self.assertGreater(r["model"][3, zyg], 0.3)  # the truth: 0.5 at frames 3-4, 0 at both ends
            self.assertEqual(r["head"].shape, (8, 4))
            self.assertFalse(r["flagged"].any())
            # the same frames as arrays, with the sequence's camera, give the same estimates
            frames = [physface.read_png(os.path.join(d, "seq", "frames", name))
                      for name in sorted(os.listdir(d + "/seq/frames"))]
            a = physface.analyze(frames, camera=d + "/seq/camera.json", response=cache)
            self.assertTrue(np.array_equal(a["model"], r["model"]))
            with self.assertRaises(physface.InputError) as e:
                physface.analyze([frames[0], frames[0][:100]])
            self.assertIn("frame 1 is", str(e.exception))
            with self.assertRaises(physface.InputError):
                physface.analyze([])
            with self.assertRaises(physface.InputError) as e:
                physface.analyze(frames, refine=11)
            self.assertIn("--refine must lie in 0..10", str(e.exception))


class ExampleTest(unittest.TestCase):
    def test_the_fitting_example_recovers_its_contractions(self):
        r = subprocess.run(["python3" if not os.path.exists("/usr/bin/python3") else "/usr/bin/python3",
                            SOURCE + "/examples/fit_contractions.py"], capture_output=True, text=True,
                           env=dict(os.environ))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("recovered", r.stdout)


if __name__ == "__main__":
    unittest.main()
