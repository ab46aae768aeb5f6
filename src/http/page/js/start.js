  // ---- Start -------------------------------------------------------------------------------

  function redrawAll() {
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
