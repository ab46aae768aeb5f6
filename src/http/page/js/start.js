// The page: plain DOM and canvas over the public /v1 API, nothing loaded from elsewhere. This is
// its entry module: it loads every part (each wires its own controls as it loads), redraws them
// all on a resize and draws the first view.

import { crawl, drawCrawl } from './crawl.js';
import { $ } from './dom.js';
import './job.js';
import { drawPath } from './result.js';
import { sweep } from './sweep.js';
import { selectTab, tabs } from './tabs.js';
import { PRESETS, drawTarget, setPoints, target } from './target.js';
import { drawWhatIf } from './whatif.js';

export function redrawAll() {
  if (!$('view-design').hidden) {
    drawTarget();
    drawPath();
    drawWhatIf();
    if (crawl.ready) drawCrawl();
  } else sweep.draw();
}
let resizeTimer = 0;
window.addEventListener('resize', () => {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    target.view = null;
    redrawAll();
  }, 100);
});

setPoints(PRESETS['s-curve'].target.points, { fit: true, record: false });
$('tolerance').value = PRESETS['s-curve'].tolerance_mm;
if (location.hash === '#sweeps') selectTab(tabs[1], false);
