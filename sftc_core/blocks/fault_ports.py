"""Fault-detector ports shared by the observer blocks (CUSUM of :mod:`sftc_core.detection`)."""
from __future__ import annotations

from .. import detection as d
from ..detection import CusumDetector
from ..ports import Port, parameter, real


def fault_detector_ports(symbol: str, unit: str, tuning=d.PRETENSION_TUNING) -> tuple:
    """Parameters and outputs of the CUSUM detector watching the estimate of ``symbol`` (in ``unit``).

    ``tuning`` is the default ``(h, delta, z_max)`` of Eq. (D2).
    """
    h, delta, clip = tuning
    return (
        parameter("cusum_h", h, "", "fault detector: CUSUM threshold h, Eq. (D2) of sftc_core/detection.py", min=0.0),
        parameter("cusum_delta", delta, "", "fault detector: CUSUM drift delta per sample, Eq. (D2)", min=0.0),
        parameter("cusum_clip", clip, "", "fault detector: the normalised update z is clipped to +-cusum_clip, Eq. (D2)", min=0.0),
        parameter("arm_time", d.DEFAULT_ARM_TIME, "s", "fault detector: time after the start before it can arm", min=0.0),
        parameter("arm_rel_std", d.DEFAULT_ARM_REL_STD, "", f"fault detector: arms once std({symbol}-hat) / {symbol}-hat is below this", min=0.0),
        parameter("alarm_hold_time", d.DEFAULT_HOLD_TIME, "s", "fault detector: the alarm clears this long after the last CUSUM crossing", min=0.0),
        parameter(f"{symbol}_healthy", 0.0, unit, f"fault detector: healthy {symbol} for the severity; 0 takes {symbol}-hat at arming", min=0.0),
        Port("fault_alarm", "output", "Boolean", False, "", f"stiffness fault detected: CUSUM of the normalised {symbol}-hat update crossed cusum_h (held alarm_hold_time)"),
        real("fault_severity", "output", 0.0, "", f"estimated relative loss 1 - {symbol}-hat / {symbol}_healthy (0 until armed)"),
        real("fault_statistic", "output", 0.0, "", "CUSUM statistic max(g+, g-), Eq. (D2); the alarm rises above cusum_h"),
    )


def detector_from(block, symbol: str, start_time: float) -> CusumDetector:
    """The detector configured by ``block``'s parameters."""
    return CusumDetector(block.cusum_h, block.cusum_delta, block.cusum_clip, block.arm_time, block.arm_rel_std,
                         block.alarm_hold_time, getattr(block, f"{symbol}_healthy"), start_time)


def publish_detector(block, det: CusumDetector) -> None:
    """Copy the detector's state to the block's outputs."""
    block.fault_alarm = det.alarm
    block.fault_severity = det.severity
    block.fault_statistic = det.statistic
