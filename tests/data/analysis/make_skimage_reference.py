#!/usr/bin/python3
"""Writes skimage_{periodic,fixed,free}.json: scikit-image's own active_contour output for the three
reference cases of skimage/segmentation/tests/test_active_contour_model.py (float64 variant).

Run with Debian's python3-skimage (0.19.3):  /usr/bin/python3 make_skimage_reference.py
The C++ tests read only the JSON files; this script documents how they were made.
"""
import json

import numpy as np
import scipy
import skimage
from skimage import data
from skimage.color import rgb2gray
from skimage.filters import gaussian
from skimage.segmentation import active_contour


def cases():
    s = np.linspace(0, 2 * np.pi, 400)
    init = np.array([100 + 100 * np.sin(s), 220 + 100 * np.cos(s)]).T
    yield ('periodic', 'astronaut.png', 'rgb2gray', 3.0, init,
           dict(alpha=0.015, beta=10, w_line=0, w_edge=1, gamma=0.001))
    init = np.array([np.linspace(136, 50, 100), np.linspace(5, 424, 100)]).T
    yield ('fixed', 'text.png', 'grey', 1.0, init,
           dict(boundary_condition='fixed', alpha=0.1, beta=1.0, w_line=-5, w_edge=0, gamma=0.1))
    init = np.array([np.linspace(70, 40, 100), np.linspace(5, 424, 100)]).T
    yield ('free', 'text.png', 'grey', 3.0, init,
           dict(boundary_condition='free', alpha=0.1, beta=1.0, w_line=-5, w_edge=0, gamma=0.1))


def main():
    for name, image_file, grey, sigma, init, kw in cases():
        img = data.astronaut() if image_file == 'astronaut.png' else data.text()
        if grey == 'rgb2gray':
            img = rgb2gray(img)
        smooth = gaussian(img, sigma, preserve_range=False)
        snake = active_contour(smooth, init, **kw)
        # smallest max_num_iter giving the same result = iterations skimage ran before its
        # convergence test stopped it
        lo, hi = 1, 2500
        while lo < hi:
            mid = (lo + hi) // 2
            if np.array_equal(active_contour(smooth, init, max_num_iter=mid, **kw), snake):
                hi = mid
            else:
                lo = mid + 1
        params = {k: (float(v) if not isinstance(v, str) else v) for k, v in kw.items()}
        params.setdefault('boundary_condition', 'periodic')
        out = {
            'case': 'test_%s_reference' % name,
            'source': 'skimage/segmentation/tests/test_active_contour_model.py, float64',
            'skimage_version': skimage.__version__,
            'numpy_version': np.__version__,
            'scipy_version': scipy.__version__,
            'image': image_file,
            'grey': grey,
            'gaussian_sigma': sigma,
            'params': params,
            'max_px_move': 1.0,
            'convergence': 0.1,
            'iterations': lo,
            'init_rc': init.tolist(),
            'expected_rc': snake.tolist(),
        }
        with open('skimage_%s.json' % name, 'w') as f:
            json.dump(out, f, indent=None, separators=(',', ':'))
            f.write('\n')
        print(name, 'iterations', lo, 'first nodes', snake[:3].tolist())


if __name__ == '__main__':
    main()
