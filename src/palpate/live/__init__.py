"""Live estimation: sensor sources, the streaming pipeline and a sensor simulator.

- :mod:`~palpate.live.rdt`: the ATI Net F/T RDT codec, calibration, sequence tracking;
- :mod:`~palpate.live.sources`: the :class:`Source` interface, Net F/T + pressure lines, replay;
- :mod:`~palpate.live.pipeline`: source → streaming estimator → file, with latency;
- :mod:`~palpate.live.simulator`: a fake Net F/T and pressure sender for tests and demos.

Nothing here prints or imports :mod:`rich`; the ``palpate live`` command does that.
"""

from .flags import Flag
from .pipeline import LIVE_COLUMNS, CsvSink, LivePipeline, LiveStats
from .rdt import RDTError, RDTRecord, SensorCalibration, SequenceTracker
from .simulator import Impairments, SensorSimulator, SimReport
from .sources import LiveSample, NetFTSource, PressureListener, ReplaySource, Source, SourceStats

__all__ = ["Flag", "LIVE_COLUMNS", "CsvSink", "LivePipeline", "LiveStats",
           "RDTError", "RDTRecord", "SensorCalibration", "SequenceTracker", "Impairments",
           "SensorSimulator", "SimReport", "LiveSample", "NetFTSource", "PressureListener",
           "ReplaySource", "Source", "SourceStats"]
