"""plot.png's 3-D panels: a short camera path far from the target is drawn large enough to
see, with its start and end frames, and the target is inside the scene panel."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402
from pydrake.common.eigen_geometry import Quaternion  # noqa: E402
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix  # noqa: E402

from drake_vs.intrinsics import CameraIntrinsics  # noqa: E402
from drake_vs.plot_scene import AXIS_COLORS, draw_camera_path, draw_scene  # noqa: E402
from drake_vs.plotting import plot_run  # noqa: E402
from drake_vs.run_log import RunLog  # noqa: E402

K = CameraIntrinsics(fx=800.0, fy=800.0, cx=319.5, cy=239.5, width=640, height=480)
P_OP = np.array([[-0.075, -0.075, 0.0], [0.075, -0.075, 0.0], [0.075, 0.075, 0.0], [-0.075, 0.075, 0.0]])


def pose_vector(X):
    q = X.rotation().ToQuaternion()
    return np.r_[q.w(), q.x(), q.y(), q.z(), X.translation()]


def demo_like_log(n=120):
    """The default demo's geometry: the camera moves ~10 cm on an arc, 0.5 m from a 15 cm target."""
    s = np.linspace(0.0, 1.0, n)
    X_WO = RigidTransform(RollPitchYaw(0.0, -np.pi / 2, 0.0), [1.2, -0.15, 0.65])
    poses = []
    for si in s:
        X_OC = RigidTransform(RollPitchYaw(0.0, 0.0, 0.6 * (1 - si)),
                              [0.06 * (1 - si) * np.cos(3 * si), 0.05 * (1 - si) * np.sin(3 * si), -0.5 - 0.1 * (1 - si)])
        poses.append(pose_vector(X_WO @ X_OC))
    zeros = np.zeros((n, 8))
    return RunLog(t=10 * s, features=zeros, desired_features=np.zeros(8), twist=np.zeros((n, 6)),
                  pose_WC=np.array(poses), pose_WO=np.tile(pose_vector(X_WO), (n, 1)), p_OP=P_OP, pixels=zeros)


def projected(ax, points):
    """Display coordinates (pixels) of 3-D data points in a drawn 3-D axes."""
    x, y, _ = proj3d.proj_transform(*np.asarray(points).T, ax.get_proj())
    return ax.transData.transform(np.c_[x, y])


def extent_fraction(ax, points):
    xy = projected(ax, points)
    box = ax.get_window_extent()
    return max(np.ptp(xy[:, 0]) / box.width, np.ptp(xy[:, 1]) / box.height)


def lines_from(ax, origin):
    """(direction, colour) of the straight 2-point lines starting at ``origin``."""
    out = []
    for line in ax.get_lines():
        x, y, z = line.get_data_3d()
        if len(x) == 2 and np.allclose([x[0], y[0], z[0]], origin):
            out.append((np.array([x[1] - x[0], y[1] - y[0], z[1] - z[0]]), line.get_color()))
    return out


def test_close_up_shows_the_path_large_with_its_start_and_end_frames():
    log = demo_like_log()
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    draw_camera_path(ax, log)
    fig.canvas.draw()
    path = log.pose_WC[:, 4:]
    assert extent_fraction(ax, path) > 0.4
    for k in (0, -1):
        R = RotationMatrix(Quaternion(log.pose_WC[k, :4])).matrix()
        drawn = lines_from(ax, path[k])
        for axis, color in enumerate(AXIS_COLORS):
            matches = [d for d, c in drawn if c == color and np.allclose(d / np.linalg.norm(d), R[:, axis], atol=1e-9)]
            assert matches, f"frame {k}: axis {'xyz'[axis]} not drawn"
    plt.close(fig)


def test_scene_holds_path_target_and_frustum_and_the_path_is_not_a_speck():
    log = demo_like_log()
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    points = draw_scene(ax, log, K)
    fig.canvas.draw()
    target = RigidTransform(RollPitchYaw(0.0, -np.pi / 2, 0.0), [1.2, -0.15, 0.65]) @ P_OP.T
    limits = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])
    for p in np.vstack([log.pose_WC[:, 4:], target.T]):
        assert np.all((limits[:, 0] <= p) & (p <= limits[:, 1]))
    # The path can take at most its share of the scene's extent (1/6 here: 10 cm of 60 cm);
    # the fitted box and the face-on view give it most of that share (a cube seen from
    # matplotlib's default view gave it 0.098 of the panel here).
    path = log.pose_WC[:, 4:]
    share = np.ptp(path, axis=0).max() / np.ptp(np.vstack([path, target.T]), axis=0).max()
    assert extent_fraction(ax, path) > 0.8 * share
    assert len(points) >= len(log.t) + 4
    plt.close(fig)


def test_plot_run_writes_the_five_panels(tmp_path):
    log = demo_like_log(40)
    plot_run(log, K, tmp_path / "plot.png", title="demo-like")
    from PIL import Image

    image = np.asarray(Image.open(tmp_path / "plot.png").convert("L"))
    assert image.shape == (1000, 1800) and image.std() > 10


def test_close_up_follows_the_target_when_it_is_what_moves():
    log = demo_like_log()
    fixed = log.pose_WC[-1].copy()
    moving = log.pose_WC.copy()
    log.pose_WO, log.pose_WC = moving, np.tile(fixed, (len(log.t), 1))  # eye-to-hand: the object moves
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    draw_camera_path(ax, log)
    fig.canvas.draw()
    assert ax.get_title().startswith("target path")
    assert extent_fraction(ax, moving[:, 4:]) > 0.4
    plt.close(fig)
