"""``detector=dict(type='results', path=PKL)``: the ``DumpResults`` pickle of any mmdet3d
detector's test run over the sequences' frames, read once for all sequences."""
from typing import List, Tuple

from .base import DetectorSource, FileKeys, check_keys, required_path
from .registry import DETECTOR_SOURCES


@DETECTOR_SOURCES.register_module(name='results')
class ResultsSource(DetectorSource):
    """Detections from an mmdet3d ``DumpResults`` pickle (samples carry ``sequence_name`` +
    ``frame_idx`` or ``lidar_path``; :func:`ctrl_plugin.sequences.detections_from_results`).

    Args:
        path: the pickle file.
    """

    name = 'results'
    batch = True

    def __init__(self, **cfg) -> None:
        super().__init__(**cfg)
        check_keys(self, ('path',))
        self.path = required_path(self, 'results file')

    def key(self, seq_dir: str, file_keys: FileKeys) -> dict:
        """See :meth:`.base.DetectorSource.key`."""
        return dict(self.to_dict(), bytes=file_keys(self.path))

    def dump_results(self, seq_root: str, pending: List[str], work_dir: str,
                     launcher: str) -> Tuple[str, List[str]]:
        """See :meth:`.base.DetectorSource.dump_results`."""
        return self.path, None  # it may hold every sequence: the caller groups them all

    def provenance(self, file_keys: FileKeys) -> dict:
        """See :meth:`.base.DetectorSource.provenance`."""
        return dict(super().provenance(file_keys), content_key=file_keys(self.path))
