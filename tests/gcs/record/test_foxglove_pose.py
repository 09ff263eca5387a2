"""The Foxglove pose conversion: NED/FRD to ENU/FLU, a whole fleet at once as each alone."""

import numpy as np

from flightmath import quaternion
from gcs.record.foxglove import enu_pose


def test_north_facing_level_vehicle_faces_enu_y_and_its_up_is_z():
    pos, q = enu_pose(np.array([1.0, 2.0, -3.0]), np.array([1.0, 0.0, 0.0, 0.0]))
    assert np.allclose(pos, [2.0, 1.0, 3.0])
    rot = quaternion.to_rotation_matrix(q)
    assert np.allclose(rot @ [1, 0, 0], [0, 1, 0]) and np.allclose(rot @ [0, 0, 1], [0, 0, 1])


def test_rows_convert_as_each_alone():
    rng = np.random.default_rng(2)
    pos = rng.normal(size=(7, 3))
    q = quaternion.normalize(rng.normal(size=(7, 4)))
    rows_pos, rows_q = enu_pose(pos, q)
    for i in range(7):
        one_pos, one_q = enu_pose(pos[i], q[i])
        assert np.allclose(rows_pos[i], one_pos, atol=1e-15)
        assert np.allclose(rows_q[i], one_q, atol=1e-12)
