"""One raw reading per sensor source, for the conformance check."""

from schemas.world import RoverReadings

SAMPLE_RAW = {
    None: None,
    "rover": RoverReadings(tick=1, sim_time=0.05, distance=1.2, wheel_left=40.0,
                           wheel_right=-20.0),
}
