import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.control.hierarchy import build_hierarchy
from gcs.control.leader_law import leader_formation_input, leader_input_bound
from gcs.mission import load_mission

MISSION = load_mission("triangle")
H = build_hierarchy(MISSION)
KMV = MISSION.vehicle.drag_per_mass_1_s
vec3 = arrays(np.float64, 3, elements=st.floats(-20, 20))
states = arrays(np.float64, (3, 3), elements=st.floats(-100, 100))


@given(states, states, vec3, vec3, vec3, st.booleans())
def test_leader_input_respects_bound_4_22(pos, vel, ref_pos, ref_vel, ref_acc, pd):
    gains = MISSION.leader_gains.as_pd() if pd else MISSION.leader_gains
    ff = KMV * ref_vel + ref_acc
    u = leader_formation_input(
        pos, vel, H.leader_edges, H.b, H.offsets_m, H.formation_center_m, ref_pos, ref_vel, ff, gains
    )
    bound = leader_input_bound(H.leader_edges, H.b, gains, KMV, ref_vel, ref_acc)
    assert np.all(np.abs(u) <= bound + 1e-9)


def test_input_vanishes_in_formation_on_a_still_leader():
    ref = np.array([1.0, 2.0, 3.0])
    pos = ref + H.offsets_m - H.formation_center_m
    u = leader_formation_input(
        pos,
        np.zeros((3, 3)),
        H.leader_edges,
        H.b,
        H.offsets_m,
        H.formation_center_m,
        ref,
        np.zeros(3),
        np.zeros(3),
        MISSION.leader_gains,
    )
    assert np.allclose(u, 0)


def test_pd_is_linear_in_small_errors():
    gains = MISSION.leader_gains.as_pd()
    ref = np.zeros(3)
    pos = H.offsets_m - H.formation_center_m
    small = np.full((3, 3), 0.01)

    def u_of(dp):
        return leader_formation_input(
            pos + dp,
            np.zeros((3, 3)),
            H.leader_edges,
            H.b,
            H.offsets_m,
            H.formation_center_m,
            ref,
            np.zeros(3),
            np.zeros(3),
            gains,
        )

    assert np.allclose(u_of(2 * small), 2 * u_of(small))
