"""The flight software's navigation states against PX4's custom modes as ground control names them."""

from fsw.cobot.topics import SELECTABLE_MODES, NavState
from fsw.core.mavlink import PX4_MODE_NAMES


def test_every_navigation_state_reports_a_mode_ground_control_names_as_its_own():
    for state in NavState:
        expected = "AUTO.LAND" if state is NavState.DESCEND else state.name.replace("_", ".", 1)
        assert PX4_MODE_NAMES[state.px4_mode] == expected


def test_every_named_mode_but_the_docked_base_s_is_one_a_user_can_select():
    assert set(SELECTABLE_MODES) == set(PX4_MODE_NAMES) - {NavState.PAIR_FOLLOW.px4_mode}
