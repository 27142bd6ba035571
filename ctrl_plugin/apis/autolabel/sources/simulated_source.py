"""``detector=dict(type='simulated', preset=..., seed=...)``: the simulated detector
(:mod:`ctrl_plugin.simulation`) perturbing the GT of every frame."""
from ....simulation import DEFAULT_PRESET, DETECTOR_PRESETS, SimulatedDetector
from ....structures import Sequence, SequenceDetections
from .base import DetectorSource, check_keys
from .registry import DETECTOR_SOURCES


@DETECTOR_SOURCES.register_module(name='simulated')
class SimulatedSource(DetectorSource):
    """Detections simulated from the GT (the benchmark's detector; needs GT in every frame).

    Args:
        preset: a name of :data:`~ctrl_plugin.simulation.DETECTOR_PRESETS` (default: the
            current detector model).
        seed: the simulation's random seed (int).
    """

    name = 'simulated'
    simulated_from_gt = True

    def __init__(self, **cfg) -> None:
        super().__init__(**cfg)
        check_keys(self, ('preset', 'seed'))
        self.preset, self.seed = cfg.get('preset', DEFAULT_PRESET), int(cfg.get('seed', 0))
        if self.preset not in DETECTOR_PRESETS:
            raise ValueError(f'detector.preset: unknown {self.preset!r}; choose from '
                             f'{sorted(DETECTOR_PRESETS)}')

    def detect(self, seq: Sequence) -> SequenceDetections:
        """See :meth:`.base.DetectorSource.detect`."""
        if any(f.gt is None for f in seq.frames):
            raise ValueError(f'sequence {seq.name!r}: the simulated detector needs GT in every '
                             'frame (it perturbs the GT); use detector.type="directory" or '
                             '"results" for unlabelled sequences')
        return SimulatedDetector(config=DETECTOR_PRESETS[self.preset],
                                 seed=self.seed).detect_sequence(seq)
