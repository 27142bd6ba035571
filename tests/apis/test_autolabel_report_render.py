"""The auto-labelling report renders in a real browser: headless Chromium opens the
self-contained ``report.html`` (pictures as base64 PNG), its DOM holds the stage and quality
tables and every picture decodes to a visible size, and a screenshot shows the coloured BEV
pictures. Needs Chromium (``apt install chromium``); skipped, visibly, where it is missing."""
import json
import shutil
import subprocess

import numpy as np
import pytest

from ctrl_plugin.apis import AutoLabeler
from tests.apis.test_autolabel import config

CHROMIUM = next((p for p in map(shutil.which, ('chromium', 'chromium-browser',
                                               'google-chrome')) if p), None)
FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--hide-scrollbars']


@pytest.mark.skipif(CHROMIUM is None, reason='needs headless Chromium (apt install chromium)')
def test_report_renders_in_headless_chromium(tiny_root, tmp_path):  # noqa: F811
    cfg = config(None)
    cfg['refiner'] = dict(config=None)
    out = tmp_path / 'out'
    AutoLabeler(cfg).run(str(tiny_root), str(out))
    page = (out / 'report.html').as_uri()
    # the images' decoded sizes, as the browser laid them out, written into the DOM
    probe = tmp_path / 'probe.html'
    probe.write_text((out / 'report.html').read_text().replace(
        '</body>', '<script>window.onload=()=>{document.title=JSON.stringify('
        '[...document.images].map(i=>[i.naturalWidth,i.naturalHeight]))}</script></body>'))
    dom = subprocess.run([CHROMIUM, *FLAGS, '--virtual-time-budget=5000', '--dump-dom',
                          probe.as_uri()], capture_output=True, text=True, timeout=120).stdout
    assert 'Quality against the GT' in dom and '<table>' in dom
    sizes = json.loads(dom.split('<title>')[1].split('</title>')[0].replace('&quot;', '"'))
    assert sizes and all(w > 100 and h > 100 for w, h in sizes)
    shot = tmp_path / 'report.png'
    subprocess.run([CHROMIUM, *FLAGS, f'--screenshot={shot}', '--window-size=1200,2400', page],
                   capture_output=True, timeout=120, check=True)
    import matplotlib.image
    rgb = matplotlib.image.imread(str(shot))[..., :3]
    assert rgb.shape[:2] == (2400, 1200)
    colourful = (rgb.max(-1) - rgb.min(-1)) > 0.3  # track colours, not text or white
    assert colourful.mean() > 0.001
    assert np.isclose(rgb[5, 5], 1.0).all()  # the page background is white
