"""Frequency-domain analysis of every controller: predicted from the code that flies, identified
from chirp flights (``gcs analyze``; results in ``docs/frequency.md``).

- ``lti.py``: discrete state spaces, frequency responses, gain/phase/disk margins and M_s;
- ``linearise.py``: the SITL's closed loop about hover, linearised from one step of the real
  flight controller and plant;
- ``predict.py``: the transfers, margins and bandwidths of each controller, and their tables;
- ``imu_noise.py``: the imu rung's rotor noise at hover, predicted from the sensors' noise through
  the real sensor models, estimator and controller;
- ``identify.py``: Welch H1 estimates and coherence from a full-rate flight log;
- ``plots.py``: Bode figures, predicted lines and identified markers.
"""
__all__ = ["lti", "linearise", "predict", "imu_noise", "identify", "plots"]
