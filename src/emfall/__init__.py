"""emfall: embodied mmWave fall detection for home robots (after the EM-Fall paper).

Radar bytes → frames → clusters → EKF tracks in the world frame → ghost and non-human
filters → per-frame geometric features → MLP drop detector + pre/post-fall rules → one fall
event per fall → decision → alerts and robot commands. A radar-and-home simulator is the
default data source. See README.md and ARCHITECTURE.md.
"""

__version__ = "0.1.0"
