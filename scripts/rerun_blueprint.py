"""The viewer layout of docs/rerun.md's Rerun screenshot (scripts/rerun-screenshot.sh):
the 3-D world from above and behind the start (NED: the eye at negative z is up), the
margins, thrust, attitude error and rotor speeds beside it. Writes a .rbl blueprint
for the application id `uav-erg` (the harness's recordings).

Usage: python scripts/rerun_blueprint.py OUT.rbl"""

from __future__ import annotations

import sys

import rerun.blueprint as rrb


UP = [0.0, 0.0, -1.0]  # NED: up is -z


def blueprint() -> rrb.Blueprint:
    world = rrb.Spatial3DView(
        origin="/world",
        name="world (NED, FRD body)",
        eye_controls=rrb.EyeControls3D(
            position=[-62.0, 2.0, -40.0], look_target=[-4.0, 34.0, 0.0], eye_up=UP
        ),
    )
    # the vehicle close up at 7 s (a fixed eye: in the viewer, double-click
    # /world/vehicle to follow it)
    vehicle = rrb.Spatial3DView(
        origin="/world",
        name="vehicle, rotors, w and the prediction",
        eye_controls=rrb.EyeControls3D(
            position=[-16.0, 20.0, -4.0], look_target=[-10.3, 25.2, -0.6], eye_up=UP
        ),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="/plots/delta_w", name="Delta_w"),
        rrb.TimeSeriesView(origin="/plots/delta_w_components", name="Delta_w by constraint"),
        rrb.TimeSeriesView(origin="/plots/thrust", name="T vs T_max [N]"),
        rrb.TimeSeriesView(origin="/plots/attitude", name="alpha~ vs Delta-alpha [deg]"),
        rrb.TimeSeriesView(origin="/plots/rotors", name="rotor speeds [rad/s]"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(world, vehicle, row_shares=[3.0, 2.0]), plots,
                       column_shares=[2.0, 1.0]),
        # played to the end (the recording's last sample) at once, then still
        rrb.TimePanel(timeline="sim_time", playback_speed=1000.0, loop_mode="off"),
        collapse_panels=True,
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    blueprint().save("uav-erg", sys.argv[1])
