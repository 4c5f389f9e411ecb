"""The operating conditions of a manoeuvre, with their defaults defined once: the paper's
swept-sine test (Table 2) at 100 km/h, 24.5° of steering-wheel amplitude, metrics at 0.5 Hz.

Every public call takes them as keyword-only options in this one order, ``speed_kmh``,
``frequency_hz``, ``amplitude_deg`` (those that apply), with these defaults; the CLI's
``--speed-kmh``, ``--frequency-hz`` and ``--amplitude-deg`` too.
"""

from __future__ import annotations

__all__ = ["SPEED_KMH", "FREQUENCY_HZ", "AMPLITUDE_DEG", "CONDITIONS"]

#: forward speed [km/h] (paper Table 2)
SPEED_KMH = 100.0
#: metric frequency [Hz] (paper §9: the normal steering-wheel operating frequency)
FREQUENCY_HZ = 0.5
#: steering-wheel amplitude of the manoeuvre [deg] (paper Table 2)
AMPLITUDE_DEG = 24.5
#: the conditions in their one order, with their defaults
CONDITIONS = {"speed_kmh": SPEED_KMH, "frequency_hz": FREQUENCY_HZ, "amplitude_deg": AMPLITUDE_DEG}
