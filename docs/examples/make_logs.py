"""Make the synthetic example logs of docs/measured.md (they are not measurements).

    python docs/examples/make_logs.py

The "car on the track" is paper-sedan with a yaw inertia of 2850 kg·m² and a cornering
stiffness scaling LKY of 1.15 (the preset has 2641.1 and 1.255): calibrating paper-sedan to
the logs should find those two. Both logs are the nonlinear model with the errors of a data
logger (rollmatch.measured.synthetic.synthetic_log): white noise on every channel (20 dB in the
sweep, 35 dB in the steps),
sensor offsets, 100 Hz with 1 ms of timing jitter, the accelerometer 0.5 m ahead of the CG
(the mapping says so), and in the sweep one 0.2 s dropout.
"""

from pathlib import Path

import rollmatch as rm
from rollmatch.measured import synthetic as S

HERE = Path(__file__).resolve().parent
TRUE = {"vehicle.yaw_inertia_kgm2": 2850.0, "tire.scaling.LKY": 1.15}


def main():
    car = rm.load_vehicle("paper-sedan").with_params(TRUE)
    sweep = S.synthetic_log(S.sweep_truth(car), seed=2026, snr_db=20.0, dropout_s=11.3)
    sweep.to_csv(HERE / "synthetic-sweep.csv", index=False, float_format="%.6g")
    step = S.step_truth(car, speed_kmh=80.0, amplitude_deg=40.0)
    steps = S.synthetic_log([step, step, step], seed=2027, snr_db=35.0, dropout_length_s=0.0)
    steps.to_csv(HERE / "synthetic-steps.csv", index=False, float_format="%.6g")


if __name__ == "__main__":
    main()
