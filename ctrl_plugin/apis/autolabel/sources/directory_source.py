"""``detector=dict(type='directory', path=DIR)``: detections written before, one
``<sequence>.npz`` (:class:`~ctrl_plugin.structures.SequenceDetections`) per sequence."""
import os

from ....structures import Sequence, SequenceDetections, check_detections_match
from .base import DetectorSource, FileKeys, check_keys, required_path
from .registry import DETECTOR_SOURCES


@DETECTOR_SOURCES.register_module(name='directory')
class DirectorySource(DetectorSource):
    """Detections read from ``<path>/<sequence>.npz`` (ego frames, one entry per frame).

    Args:
        path: the directory of the detection files.
    """

    name = 'directory'

    def __init__(self, **cfg) -> None:
        super().__init__(**cfg)
        check_keys(self, ('path',))
        self.path = required_path(self, 'directory')

    def file_of(self, sequence: str) -> str:
        """The detection file of one sequence."""
        return os.path.join(self.path, f'{sequence}.npz')

    def key(self, seq_dir: str, file_keys: FileKeys) -> dict:
        """See :meth:`.base.DetectorSource.key`."""
        return dict(self.to_dict(), bytes=file_keys(self.file_of(
            os.path.basename(os.path.normpath(seq_dir)))))

    def detect(self, seq: Sequence) -> SequenceDetections:
        """See :meth:`.base.DetectorSource.detect`."""
        path = self.file_of(seq.name)
        if not os.path.isfile(path):
            raise FileNotFoundError(f'detector.path {self.path}: no detections of sequence '
                                    f'{seq.name!r} ({seq.name}.npz)')
        det = SequenceDetections.load(path)
        check_detections_match(det, seq.name, seq.timestamps, f'detections of {seq.name!r}')
        return det
