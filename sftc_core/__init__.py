"""Equations of the stiffness-fault-tolerant control strategy, in plain Python.

This package holds every equation of the paper exactly once. It has no FMI
imports: the FMU scripts in ``fmus/`` wrap it, ``build_fmus.py`` bundles it into
each FMU's ``resources/`` under a unique name, and the tests import it directly.

Modules
-------
errors      exception types shared by the project
loads       output-side loads: pendulum Eq. (20), lever Eq. (51)
maccepa     MACCEPA elastic torque Eq. (18), stiffness Eq. (19), friction Eq. (21),
            dynamics Eq. (6) and the sub-stepped plant integrator
newton      safeguarded Newton-Raphson for Eq. (3)/(33)
impedance   impedance law Eqs. (1)-(2) and stiffness adaptation Eq. (17)
controller_sea  SEA controller (trajectory generation + impedance law) for the MACCEPA
ukf_pretension  UKF of Section 4.4.1, Eqs. (37)-(44)
stimuli     reference trajectories, fault schedules, interaction torques
stability   linearised closed loop, Eq. (7), continuous and sampled-data spectra
"""

__all__ = []
