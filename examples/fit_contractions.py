"""Fit muscle contractions to a target face mesh with the physics in the loop (numpy only).

The target here is made by the model itself from known contractions, so the script can say how
close it came; point TARGET at your own (N, 3) array in the scene mesh's vertex order (a scan
registered to the default face, a sculpted shape, another tool's output) to fit that instead.

Gauss-Newton on the vertex residual, with a finite-difference Jacobian (one equilibrium per
muscle per iteration) and each step projected onto the contractions' range [0, 1]:

    PYTHONPATH=build/python python3 examples/fit_contractions.py
"""
import time

import numpy as np

import physface

face = physface.load_scene()
MUSCLES = ["zygomatic_major_left", "zygomatic_major_right", "frontalis_inner_left", "angular_depressor_right"]
TRUE = np.array([0.6, 0.4, 0.5, 0.3])


def shape(c):
    """The settled epidermis under contractions c of MUSCLES."""
    return face.equilibrium(face.controls(muscles=dict(zip(MUSCLES, map(float, c)))))


TARGET = shape(TRUE)
relaxed = shape(np.zeros(len(MUSCLES)))

start = time.perf_counter()
c = np.full(len(MUSCLES), 0.2)
h = 0.02
for iteration in range(6):
    x = shape(c)
    r = (x - TARGET).ravel()
    # one column per muscle: d(positions)/d(contraction), forward differences inside [0, 1]
    J = np.empty((r.size, len(MUSCLES)))
    for k in range(len(MUSCLES)):
        step = h if c[k] + h <= 1 else -h
        probe = c.copy()
        probe[k] += step
        J[:, k] = (shape(probe) - x).ravel() / step
    delta, *_ = np.linalg.lstsq(J, -r, rcond=None)
    c = np.clip(c + delta, 0, 1)
    rms = physface.compare(shape(c), TARGET)["rms"]
    print(f"iteration {iteration + 1}: contractions {np.round(c, 4)}, RMS to the target {rms:.2e} cm")
    if rms < 1e-5:
        break

motion = physface.compare(TARGET, relaxed)["rms"]
error = np.abs(c - TRUE).max()
print(f"recovered {dict(zip(MUSCLES, np.round(c, 4)))} in {time.perf_counter() - start:.1f} s;"
      f" largest contraction error {error:.1e} (the target moves the skin {motion:.3f} cm RMS)")
if error > 0.02:
    raise SystemExit("the fit did not recover the contractions")
