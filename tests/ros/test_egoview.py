"""The ego-view camera image (ros/egoview.py), its CameraInfo, and the frames codec (/sim/tf,
/sim/tf_static)."""
import numpy as np

from stgat_hrl_ros.core.perception.sensor import make_sensor
from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS
from stgat_hrl_ros.ros.egoview import EGO_COLOUR, SEEN, UNSEEN, camera_info, render_ego_view, view_scale


def _ego(yaw=0.7):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]] = 10.0, -4.0, yaw
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def _car(i, ahead, left, ego):
    o = np.zeros(len(OBJ_FIELDS))
    yaw = ego[EGO["yaw"]]
    o[OBJ["id"]] = i
    o[OBJ["x"]] = ego[EGO["x"]] + ahead * np.cos(yaw) - left * np.sin(yaw)
    o[OBJ["y"]] = ego[EGO["y"]] + ahead * np.sin(yaw) + left * np.cos(yaw)
    o[OBJ["yaw"]], o[OBJ["length"]], o[OBJ["width"]] = yaw, 5.0, 2.0
    return o


def _has(img, colour, rows, cols):
    return (img[rows, cols] == colour).all(axis=-1).any()


def test_ego_view_is_heading_up_and_marks_what_the_sensor_sees():
    ego = _ego()
    rig = make_sensor("front", fov_deg=90.0)
    ahead, behind = _car(1, 20.0, 0.0, ego), _car(2, -15.0, 0.0, ego)   # seen / outside the wedge
    w, h = 320, 240
    img = render_ego_view(ego, np.stack([ahead, behind]), rig, w, h)
    assert img.shape == (h, w, 3) and img.dtype == np.uint8
    mpp = view_scale(rig, h)
    cx, cy = w // 2, int(h * 0.75)
    up = cy - int(20.0 / mpp)                                  # 20 m ahead = straight up, whatever the yaw
    assert _has(img, SEEN, slice(up - 3, up + 4), slice(cx - 3, cx + 4))
    down = cy + int(15.0 / mpp)
    assert _has(img, UNSEEN, slice(down - 6, down + 7), slice(cx - 6, cx + 7))
    assert not _has(img, SEEN, slice(down - 6, down + 7), slice(cx - 6, cx + 7))
    assert _has(img, EGO_COLOUR, slice(cy - 3, cy + 4), slice(cx - 3, cx + 4))
    # the same scene with the ego turned: the picture is the same (heading-up)
    ego2 = _ego(yaw=-2.0)
    img2 = render_ego_view(ego2, np.stack([_car(1, 20.0, 0.0, ego2), _car(2, -15.0, 0.0, ego2)]), rig, w, h)
    assert _has(img2, SEEN, slice(up - 3, up + 4), slice(cx - 3, cx + 4))
    # surround: the car behind is seen too
    img3 = render_ego_view(ego, np.stack([ahead, behind]), make_sensor("surround"), w, h)
    assert _has(img3, SEEN, slice(down - 6, down + 7), slice(cx - 6, cx + 7))


def test_camera_info_holds_the_view_scale():
    m = camera_info(123, 320, 240, 0.25)
    assert (m.width, m.height, m.header.frame_id) == (320, 240, "sim_camera")
    assert list(m.k) == [4.0, 0.0, 160.0, 0.0, 4.0, 180.0, 0.0, 0.0, 1.0]
    assert list(camera_info(1, 320, 240, 0.0).k) == [0.0] * 9      # the map render: uncalibrated


def test_frames_codec_round_trip():
    from stgat_hrl_ros.ros.codecs.frames import decode_transform, encode_ego_transform, encode_sensor_transform

    ego = _ego(yaw=1.25)
    m = encode_ego_transform(5, ego)
    assert (m.header.frame_id, m.child_frame_id) == ("map", "ego_vehicle")
    x, y, yaw = decode_transform(m)
    assert (x, y) == (10.0, -4.0) and abs(yaw - 1.25) < 1e-12
    s = encode_sensor_transform(5, 1.5)
    assert (s.header.frame_id, s.child_frame_id) == ("ego_vehicle", "sim_camera")
    assert decode_transform(s, "/sim/tf_static")[0] == 1.5
