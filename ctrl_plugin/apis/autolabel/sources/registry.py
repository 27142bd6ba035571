"""The registry of detector sources: ``detector=dict(type=NAME, ...)`` of an auto-labelling
config builds ``DETECTOR_SOURCES.get(NAME)(**rest)``. Register your own source with
``@DETECTOR_SOURCES.register_module(name='mine')`` on a :class:`~.base.DetectorSource`
subclass (imported before the config is read, e.g. through ``custom_imports``)."""
from mmengine.registry import Registry

DETECTOR_SOURCES = Registry('detector source')


def build_detector_source(cfg) -> 'object':
    """The source of a ``detector`` config dict (``type`` names a registered source); a
    ``ValueError`` naming ``detector.type`` or the field the source refuses."""
    cfg = dict(cfg or {})
    kind = cfg.pop('type', None)
    cls = DETECTOR_SOURCES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ValueError(f'detector.type: expected one of {sorted(DETECTOR_SOURCES.module_dict)}'
                         f', got {kind!r}')
    try:
        return cls(**cfg)
    except TypeError as err:  # an unknown or missing keyword of the source
        raise ValueError(f'detector ({kind}): {err}') from None
