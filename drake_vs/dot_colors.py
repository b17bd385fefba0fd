"""The default dot palette, apart from the dot tracker (drake_vs.dots) so that the target models
(drake_vs.target_model, which every scenario's schema imports) do not import the tracker."""

import numpy as np

#: A default palette (RGB, uint8): red, green, blue, yellow, magenta, cyan.
DEFAULT_DOT_COLORS = np.array(
    [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [255, 0, 255], [0, 255, 255]], dtype=np.uint8)
