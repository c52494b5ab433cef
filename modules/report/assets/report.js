// The report pages' script: sortable tables, and the niivue viewer of qc/report.html (data from
// the <script> files report-t1.js and report-data.js, so the page works from file://).
(function () {
  'use strict';
  function cellValue(row, column, numeric) {
    var t = row.cells[column] ? row.cells[column].textContent.trim() : '';
    if (!numeric) return t.toLowerCase();
    var v = parseFloat(t);
    return isNaN(v) ? -Infinity : v;
  }
  document.querySelectorAll('table.sortable').forEach(function (table) {
    var heads = table.tHead ? table.tHead.rows[0].cells : [];
    Array.prototype.forEach.call(heads, function (th, column) {
      th.addEventListener('click', function () {
        var numeric = th.getAttribute('data-type') === 'num';
        var ascending = !th.classList.contains('sorted-asc');
        Array.prototype.forEach.call(heads, function (h) { h.classList.remove('sorted-asc', 'sorted-desc'); });
        th.classList.add(ascending ? 'sorted-asc' : 'sorted-desc');
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (a, b) {
          var x = cellValue(a, column, numeric), y = cellValue(b, column, numeric);
          return (x < y ? -1 : x > y ? 1 : 0) * (ascending ? 1 : -1);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  });

  var status = document.getElementById('viewer-status');
  function say(text, failed) {
    if (status) status.textContent = text;
    document.body.setAttribute('data-viewer', failed ? 'failed' : text === 'ready' ? 'ready' : 'loading');
  }
  if (!document.getElementById('viewer-slices')) return;
  if (!window.niivue || !window.BRAINMATCH_DATA) { say('The viewer or its data is missing.', true); return; }
  var data = window.BRAINMATCH_DATA;
  function buffer(b64) {
    var s = atob(b64), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; ++i) u[i] = s.charCodeAt(i);
    return u.buffer;
  }
  // niivue's orient shader lifts every value above the colour map's minimum to at least
  // 2/256 of the table (its issue 1139), which blends label 0 with label 1 and makes it
  // opaque when the table is long; transparent entries below 0 keep 0 on its own texel.
  function labelColormap(lut) {
    var top = lut.reduce(function (m, e) { return Math.max(m, e[0]); }, 0);
    var pad = Math.ceil((top + 1) / 120) + 1;
    var cm = { R: [0, 0], G: [0, 0], B: [0, 0], A: [0, 0], I: [-pad, 0], labels: ['', ''] };
    lut.forEach(function (e) {
      cm.I.push(e[0]);
      cm.R.push(parseInt(e[1].substr(1, 2), 16));
      cm.G.push(parseInt(e[1].substr(3, 2), 16));
      cm.B.push(parseInt(e[1].substr(5, 2), 16));
      cm.A.push(255);
      cm.labels.push(e[2]);
    });
    return cm;
  }
  async function start() {
    var slices = new niivue.Niivue({ backColor: [0, 0, 0, 1], show3Dcrosshair: false, isColorbar: false });
    await slices.attachToCanvas(document.getElementById('viewer-slices'));
    var labels = null;
    if (window.BRAINMATCH_T1) {
      slices.addVolume(await niivue.NVImage.loadFromBase64({ base64: window.BRAINMATCH_T1, name: 't1.nii.gz' }));
    }
    if (data.labels) {
      labels = await niivue.NVImage.loadFromBase64({ base64: data.labels.base64, name: 'dseg.nii.gz', opacity: 0.5 });
      labels.setColormapLabel(labelColormap(data.labels.lut));
      slices.addVolume(labels);
    }
    slices.setSliceType(slices.sliceTypeMultiplanar);
    var slider = document.getElementById('label-opacity');
    if (slider && labels) {
      slider.addEventListener('input', function () {
        slices.setOpacity(slices.volumes.indexOf(labels), slider.value / 100);
      });
    }
    if (data.surface) {
      var surface = new niivue.Niivue({ backColor: [1, 1, 1, 1], show3Dcrosshair: false });
      await surface.attachToCanvas(document.getElementById('viewer-surface'));
      var mesh = new niivue.NVMesh(new Float32Array(buffer(data.surface.points)),
        new Uint32Array(buffer(data.surface.triangles)), 'surface', new Uint8Array(buffer(data.surface.colours)),
        1, true, surface.gl);
      surface.addMesh(mesh);
      surface.setSliceType(surface.sliceTypeRender);
      surface.setRenderAzimuthElevation(270, 15);
    }
    say('ready');
  }
  say('loading the viewer…');
  start().catch(function (e) { say('The viewer failed: ' + e, true); console.error(e); });
})();
