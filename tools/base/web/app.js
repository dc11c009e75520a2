/* ripwatch base station page: the state from /api/state and /api/events
 * (Server-Sent Events), drawn on a Leaflet map and in the side panel.
 * window.ripwatch holds what is drawn (for people debugging, and for the
 * browser test): the last state, the rip markers' positions, the alarm. */
(function () {
  'use strict';
  var rw = window.ripwatch = {
    state: null, lists: null, markers: {}, faded: {}, alarm: { active: false, tones: 0, clearTones: 0, keys: [] },
    sse: 'connecting', updates: 0, drones: {}, gridCells: 0
  };
  var $ = function (id) { return document.getElementById(id); };
  var skew = 0; /* server clock - this clock, s */
  var map = L.map('map', { zoomControl: true, attributionControl: true, zoomSnap: 0.25 });
  map.setView([0, 0], 2);
  L.control.scale({ metric: true, imperial: false, maxWidth: 160 }).addTo(map);
  map.createPane('grid'); map.getPane('grid').style.zIndex = 350;
  var gridLayer = L.layerGroup().addTo(map), graticule = L.layerGroup().addTo(map);
  var footLayer = L.layerGroup().addTo(map), ripLayer = L.layerGroup().addTo(map);
  var fitted = false, grids = {}, gridSeq = {}, renderers = {}, listsRev = -1;

  /* ---- colours: one map for the grid, its bar and the rips ---- */
  var STOPS = [[0, [0, 0, 4]], [0.25, [87, 16, 110]], [0.5, [188, 55, 84]], [0.75, [249, 142, 9]], [1, [252, 255, 164]]];
  function colour(t) {
    t = Math.max(0, Math.min(1, t));
    for (var i = 1; i < STOPS.length; i++) {
      if (t <= STOPS[i][0]) {
        var a = STOPS[i - 1], b = STOPS[i], f = (t - a[0]) / (b[0] - a[0]);
        return [0, 1, 2].map(function (k) { return Math.round(a[1][k] + f * (b[1][k] - a[1][k])); });
      }
    }
    return STOPS[STOPS.length - 1][1];
  }
  function css(c) { return 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')'; }
  /* a rip's fill by its strength (the offshore current), its opacity by its likelihood */
  var STRENGTH = [[0.3, '#ff9f1a', 'under 0.3 m/s'], [0.6, '#ff1a00', '0.3-0.6 m/s'], [1e9, '#a0005a', 'over 0.6 m/s']];
  function strength(v) { for (var i = 0; i < STRENGTH.length; i++) if (v < STRENGTH[i][0]) return STRENGTH[i][1]; return STRENGTH[2][1]; }
  var legend = L.control({ position: 'bottomright' });
  legend.onAdd = function () {
    var d = L.DomUtil.create('div', 'legend');
    d.innerHTML = '<b>current</b>' + STRENGTH.map(function (s) { return '<div><span style="background:' + s[1] + '"></span>' + s[2] + '</div>'; }).join('');
    return d;
  };
  legend.addTo(map);
  (function drawBar() {
    var cv = $('cbar'), g = cv.getContext('2d');
    for (var y = 0; y < cv.height; y++) { g.fillStyle = css(colour(1 - y / (cv.height - 1))); g.fillRect(0, y, cv.width, 1); }
  })();

  /* ---- text ---- */
  function esc(s) { return String(s).replace(/[&<>"']/g, function (c) { return '&#' + c.charCodeAt(0) + ';'; }); }
  function now() { return Date.now() / 1000 + skew; }
  function ago(t) {
    var s = Math.max(0, now() - t);
    if (s < 90) return Math.round(s) + ' s';
    if (s < 5400) return Math.round(s / 60) + ' min';
    return (s / 3600).toFixed(1) + ' h';
  }
  function hhmm(t) { var d = new Date(t * 1000); return d.toISOString().substr(11, 8) + 'Z'; }
  function compass(b) { return ['N', 'NE', 'E', 'SE', 'S', 'SW', 'W', 'NW'][Math.round(b / 45) % 8]; }

  /* ---- geometry: local metres around a point ---- */
  var R = 6371008.8, D = Math.PI / 180;
  function toXY(o, lat, lon) { return [(lon - o[1]) * D * R * Math.cos(o[0] * D), (lat - o[0]) * D * R]; }
  function toLL(o, x, y) { return [o[0] + y / R / D, o[1] + x / (R * Math.cos(o[0] * D)) / D]; }
  function offset(lat, lon, m, bearing) { return toLL([lat, lon], m * Math.sin(bearing * D), m * Math.cos(bearing * D)); }
  /* the homography from grid (u, v) to metres through four point pairs */
  function homography(src, dst) {
    var A = [], b = [];
    for (var i = 0; i < 4; i++) {
      var u = src[i][0], v = src[i][1], x = dst[i][0], y = dst[i][1];
      A.push([u, v, 1, 0, 0, 0, -u * x, -v * x]); b.push(x);
      A.push([0, 0, 0, u, v, 1, -u * y, -v * y]); b.push(y);
    }
    for (var c = 0; c < 8; c++) { /* Gauss-Jordan with partial pivoting */
      var p = c;
      for (var r = c + 1; r < 8; r++) if (Math.abs(A[r][c]) > Math.abs(A[p][c])) p = r;
      if (Math.abs(A[p][c]) < 1e-12) return null;
      var t = A[c]; A[c] = A[p]; A[p] = t; t = b[c]; b[c] = b[p]; b[p] = t;
      for (r = 0; r < 8; r++) {
        if (r === c) continue;
        var f = A[r][c] / A[c][c];
        for (var k = c; k < 8; k++) A[r][k] -= f * A[c][k];
        b[r] -= f * b[c];
      }
    }
    var h = b.map(function (v, i) { return v / A[i][i]; });
    return function (u, v) {
      var w = h[6] * u + h[7] * v + 1;
      return [(h[0] * u + h[1] * v + h[2]) / w, (h[3] * u + h[4] * v + h[5]) / w];
    };
  }

  /* ---- the alarm: a tone every 2.5 s while a rip is not acknowledged ---- */
  var audio = null;
  function audioCtx() {
    if (!audio) { try { audio = new (window.AudioContext || window.webkitAudioContext)(); } catch (e) { audio = null; } }
    return audio;
  }
  function soundButton() {
    var a = audioCtx(), b = $('sound');
    var on = a && a.state === 'running';
    b.textContent = on ? 'Sound: on' : 'Sound: tap to enable';
    rw.alarm.sound = on;
    $('alarm-sound').hidden = on;
  }
  $('sound').addEventListener('click', function () { var a = audioCtx(); if (a) a.resume().then(soundButton); });
  document.addEventListener('pointerdown', function () { var a = audioCtx(); if (a && a.state !== 'running') a.resume().then(soundButton); }, { once: true });
  /* two beeps (880 and 660 Hz) for a new rip, one low one (440 Hz) for a clear */
  function tone(clear) {
    var a = audioCtx();
    if (!a) return;
    if (a.state !== 'running') { a.resume().then(soundButton); soundButton(); return; }
    var t0 = a.currentTime;
    (clear ? [0] : [0, 0.35]).forEach(function (dt, i) {
      var o = a.createOscillator(), g = a.createGain();
      o.type = 'square'; o.frequency.value = clear ? 440 : (i ? 660 : 880);
      g.gain.setValueAtTime(0.0001, t0 + dt);
      g.gain.exponentialRampToValueAtTime(0.3, t0 + dt + 0.02);
      g.gain.exponentialRampToValueAtTime(0.0001, t0 + dt + 0.3);
      o.connect(g); g.connect(a.destination); o.start(t0 + dt); o.stop(t0 + dt + 0.32);
    });
    if (clear) rw.alarm.clearTones++; else rw.alarm.tones++;
    soundButton();
  }
  setInterval(function () { if (rw.alarm.active) tone(false); }, 2500);
  $('alarm-sound').addEventListener('click', function () { var a = audioCtx(); if (a) a.resume().then(soundButton); });
  $('ack-by').value = localStorage.getItem('ripwatch.ackBy') || '';
  $('ack').addEventListener('click', function () {
    var by = $('ack-by').value.trim();
    if (!by) { $('ack-by').focus(); $('ack-by').placeholder = 'your name first'; return; }
    if (new TextEncoder().encode(by).length > 63) { $('ack-status').textContent = 'name too long (63 bytes at most)'; return; }
    localStorage.setItem('ripwatch.ackBy', by);
    $('ack-status').textContent = 'acknowledging…';
    rw.alarm.keys.forEach(function (key) {
      var body = new URLSearchParams({ key: key, by: by });
      fetch('/api/ack', { method: 'POST', headers: { 'X-Ripwatch': '1' }, body: body })
        .then(function (r) { return r.text().then(function (t) { if (!r.ok) throw new Error(key + ': ' + t); }); })
        .then(function () { $('ack-status').textContent = ''; return fetch('/api/state'); })
        .then(function (r) { return r.json(); }).then(render)
        .catch(function (e) { $('ack-status').textContent = 'not acknowledged: ' + (e.message || 'the station did not answer'); });
    });
  });

  /* ---- drawing ---- */
  function drawGraticule() {
    graticule.clearLayers();
    if (rw.tiles) return;
    var b = map.getBounds(), c = map.getCenter(), o = [c.lat, c.lng];
    var w = toXY(o, c.lat, b.getEast())[0] - toXY(o, c.lat, b.getWest())[0];
    var step = [5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 50000, 100000].find(function (s) { return w / s <= 10; }) || 1e6;
    var sw = toXY(o, b.getSouth(), b.getWest()), ne = toXY(o, b.getNorth(), b.getEast());
    var st = { color: '#7a8a99', weight: 1, opacity: 0.8, interactive: false };
    for (var x = Math.ceil(sw[0] / step) * step; x <= ne[0]; x += step)
      L.polyline([toLL(o, x, sw[1]), toLL(o, x, ne[1])], st).addTo(graticule);
    for (var y = Math.ceil(sw[1] / step) * step; y <= ne[1]; y += step)
      L.polyline([toLL(o, sw[0], y), toLL(o, ne[0], y)], st).addTo(graticule);
    $('grid-caption').dataset.step = step;
  }
  map.on('moveend', drawGraticule);

  function drawGridOnMap() {
    gridLayer.clearLayers();
    var n = 0;
    (rw.state ? rw.state.units : []).forEach(function (u) {
      var g = grids[u.name], fp = u.footprint;
      if (!g || !fp || fp.length !== 4) return;
      var o = [fp[0].lat, fp[0].lon];
      var H = homography(fp.map(function (p) { return [p.u, p.v]; }), fp.map(function (p) { return toXY(o, p.lat, p.lon); }));
      if (!H) return;
      var v0 = Math.floor(Math.min(fp[0].v, fp[1].v)), v1 = Math.ceil(Math.max(fp[2].v, fp[3].v));
      var rend = renderers[u.name] || (renderers[u.name] = L.canvas({ pane: 'grid' }));
      for (var j = Math.max(0, v0); j < Math.min(g.h, v1); j++) {
        for (var i = 0; i < g.w; i++) {
          var val = g.cells[j * g.w + i] / 255;
          if (val < 0.1) continue;
          var q = [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]].map(function (p) { var m = H(p[0], p[1]); return toLL(o, m[0], m[1]); });
          L.polygon(q, { renderer: rend, stroke: false, fillColor: css(colour(val)), fillOpacity: 0.55, interactive: false }).addTo(gridLayer);
          n++;
        }
      }
    });
    rw.gridCells = n;
  }

  function gridCanvas(name) {
    var id = 'grid-' + name, cv = document.getElementById(id);
    if (!cv) {
      cv = document.createElement('canvas'); cv.id = id; cv.className = 'grid-canvas'; cv.title = name;
      $('grid-canvases').appendChild(cv);
    }
    return cv;
  }
  function drawGridPicture(u) {
    var g = grids[u.name];
    if (!g) return;
    var cv = gridCanvas(u.name);
    cv.width = g.w; cv.height = g.h;
    var ctx = cv.getContext('2d'), img = ctx.createImageData(g.w, g.h);
    for (var k = 0; k < g.w * g.h; k++) {
      var c = colour(g.cells[k] / 255);
      img.data[4 * k] = c[0]; img.data[4 * k + 1] = c[1]; img.data[4 * k + 2] = c[2]; img.data[4 * k + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    $('grid-caption').textContent = g.w + ' x ' + g.h + ' cells a unit, as the camera sees it (the map shows it on the ground); ' + rw.state.units.map(function (x) { return x.name; }).join(', ');
  }

  function fetchGrids(st) {
    st.units.forEach(function (u) {
      if (!u.grid || gridSeq[u.name] === u.grid.seq) return;
      gridSeq[u.name] = u.grid.seq;
      fetch('/api/grid?unit=' + encodeURIComponent(u.name)).then(function (r) { return r.ok ? r.json() : null; })
        .then(function (g) {
          if (!g) return;
          grids[u.name] = g;
          drawGridPicture(u);
          drawGridOnMap();
        }).catch(function () { gridSeq[u.name] = -1; });
    });
  }


  function drawRips(st) {
    ripLayer.clearLayers();
    var seen = {};
    st.rips.forEach(function (r) {
      seen[r.key] = true;
      if (r.lat === null) return;
      var ll = [r.lat, r.lon], rad = Math.max(r.radius_m, 3);
      L.circle(ll, { radius: rad, color: '#000', weight: 4, fillColor: strength(r.speed_m_s), fillOpacity: 0.25 + 0.45 * r.likelihood_peak }).addTo(ripLayer);
      L.circle(ll, { radius: rad, color: r.acknowledged ? '#000' : '#d00000', weight: 2, fill: false, dashArray: r.acknowledged ? '6 6' : null }).addTo(ripLayer);
      var len = Math.max(rad * 1.8, 25), tip = offset(r.lat, r.lon, len, r.heading_deg);
      var l1 = offset(tip[0], tip[1], len * 0.3, r.heading_deg + 150), l2 = offset(tip[0], tip[1], len * 0.3, r.heading_deg - 150);
      L.polyline([ll, tip], { color: '#000', weight: 5 }).addTo(ripLayer);
      L.polygon([tip, l1, l2], { color: '#000', weight: 2, fillColor: '#000', fillOpacity: 1 }).addTo(ripLayer);
      var m = L.marker(ll, { opacity: 0, keyboard: false, interactive: false }).addTo(ripLayer);
      m.bindTooltip(r.key + '  ' + r.speed_m_s.toFixed(2) + ' m/s  ' + ago(r.raised), { permanent: true, direction: 'right', className: 'rip-label', offset: [rad > 30 ? 12 : 8, 0] });
      rw.markers[r.key] = { lat: r.lat, lon: r.lon, radius_m: rad, heading_deg: r.heading_deg, speed_m_s: r.speed_m_s };
    });
    Object.keys(rw.markers).forEach(function (k) {
      if (seen[k]) return;
      var m = rw.markers[k]; /* cleared: it fades out over 10 s on the map */
      delete rw.markers[k];
      var c = L.circle([m.lat, m.lon], { radius: m.radius_m, color: '#555', weight: 2, fillOpacity: 0.3, dashArray: '4 6' }).addTo(map);
      rw.faded[k] = { lat: m.lat, lon: m.lon, at: Date.now() };
      Object.keys(rw.faded).forEach(function (f) { if (Date.now() - rw.faded[f].at > 60000) delete rw.faded[f]; });
      var t0 = Date.now(), iv = setInterval(function () {
        var f = 1 - (Date.now() - t0) / 10000;
        if (f <= 0) { map.removeLayer(c); clearInterval(iv); return; }
        c.setStyle({ opacity: f, fillOpacity: 0.3 * f });
      }, 250);
    });
  }

  function drawDrones(st) {
    footLayer.clearLayers();
    st.units.forEach(function (u) {
      if (u.footprint) {
        L.polygon(u.footprint.map(function (p) { return [p.lat, p.lon]; }), { color: '#003a8c', weight: 3, fill: false, dashArray: '10 6', interactive: false }).addTo(footLayer);
      }
      if (u.drone) {
        var d = u.drone;
        L.circleMarker([d.lat, d.lon], { radius: 9, color: '#fff', weight: 3, fillColor: '#003a8c', fillOpacity: 1 })
          .bindTooltip(esc(u.name) + ' ' + d.height_m.toFixed(0) + ' m', { permanent: true, direction: 'left', className: 'rip-label' }).addTo(footLayer);
        var tip = offset(d.lat, d.lon, Math.max(15, d.height_m * 0.4), d.heading_deg);
        L.polyline([[d.lat, d.lon], tip], { color: '#003a8c', weight: 3 }).addTo(footLayer);
        rw.drones[u.name] = { lat: d.lat, lon: d.lon };
      }
    });
  }

  function fit(st) {
    if (fitted) return;
    var pts = [];
    st.units.forEach(function (u) {
      if (u.footprint) u.footprint.forEach(function (p) { pts.push([p.lat, p.lon]); });
      if (u.drone) pts.push([u.drone.lat, u.drone.lon]);
    });
    st.rips.forEach(function (r) { if (r.lat !== null) pts.push([r.lat, r.lon]); });
    if (!pts.length) return;
    map.fitBounds(L.latLngBounds(pts).pad(0.15), { maxZoom: 19 });
    fitted = true;
  }

  function unitHtml(u) {
    var link = '<span class="link-' + u.link + '">' + u.link.toUpperCase() + '</span> since ' + hhmm(u.link_since);
    var s = '<div class="unit" data-unit="' + esc(u.name) + '"><div><span class="name">' + esc(u.name) + '</span> ' + link + '</div>';
    if (u.state) {
      s += '<div>' + esc(u.state) + ', ' + u.frames + ' frames, ' + u.fps.toFixed(1) + ' fps, ' + u.dropped + ' dropped</div>';
      if (u.glare >= 0.1) s += '<div class="glare">sun glitter over ' + Math.round(u.glare * 100) + ' % of the sea in view: rips there can go unseen</div>';
      s += '<div class="small">pose ' + u.pose + (u.drone ? ', drone ' + u.drone.height_m.toFixed(0) + ' m up, camera ' + u.drone.heading_deg.toFixed(0) + '°' : '') + '; last update ' + ago(u.last_update) + ' ago</div>';
    }
    if (u.link_message) s += '<div class="small">' + esc(u.link_message) + '</div>';
    return s + '</div>';
  }

  function ripHtml(r, cleared) {
    var s = '<div class="' + (cleared ? 'crip' : 'rip' + (r.acknowledged ? ' acked' : '')) + '" data-key="' + r.key + '">';
    s += '<div><span class="key">' + r.key + '</span> ' + (cleared ? 'cleared ' + hhmm(r.cleared) : 'raised ' + ago(r.raised) + ' ago') + ' &middot; ' + esc(r.unit_names) + '</div>';
    s += '<div>current <b>' + r.speed_m_s.toFixed(2) + (r.speed_sigma_m_s ? ' ± ' + r.speed_sigma_m_s.toFixed(2) : '') + ' m/s</b> towards ' + r.heading_deg.toFixed(0) + '° (' + compass(r.heading_deg) + ', offshore)</div>';
    s += '<div class="small">why: evidence ' + r.evidence.toFixed(1) + ' standard errors, likelihood peak ' + r.likelihood_peak.toFixed(2) + ', seen for ' + r.seen_s.toFixed(0) + ' s, confidence ' + Math.round(r.confidence * 100) + ' %</div>';
    if (r.lat !== null) {
      s += '<div class="small">' + r.area_m2 + ' m² at ' + r.lat.toFixed(6) + ', ' + r.lon.toFixed(6);
      if (r.from_drone_m !== undefined) s += '; ' + r.from_drone_m + ' m ' + compass(r.from_drone_bearing_deg) + ' of the drone';
      s += '; the beach is ' + compass((r.heading_deg + 180) % 360) + ' of it';
      s += '</div>';
    } else s += '<div class="small">no position (the unit has no camera pose)</div>';
    if (r.acknowledged) s += '<div class="small">acknowledged by ' + esc(r.acknowledged.by) + ' at ' + hhmm(r.acknowledged.at) + '</div>';
    return s + '</div>';
  }

  /* The cleared rips and the events: fetched when their revision changes. A
   * clear is never silent: each new one is said in a banner with a low tone. */
  var knownCleared = null;
  function fetchLists() {
    fetch('/api/lists').then(function (r) { return r.json(); }).then(function (l) {
      rw.lists = l;
      $('cleared-list').innerHTML = l.cleared.length ? l.cleared.map(function (r) { return ripHtml(r, true); }).join('') : '<p class="none">none</p>';
      $('event-list').innerHTML = l.events.map(function (e) {
        return '<li>' + hhmm(e.at) + ' ' + e.key + ' <b>' + e.event + '</b> ' + esc(e.unit) + (e.event === 'acknowledged' ? ' by ' + esc(e.by) : (e.lat !== null ? ' ' + e.speed_m_s.toFixed(2) + ' m/s' : '')) + '</li>';
      }).join('');
      var now = {}, fresh = [];
      l.cleared.forEach(function (c) { var id = c.key + '@' + c.cleared; now[id] = true; if (knownCleared && !knownCleared[id]) fresh.push(c); });
      if (fresh.length) {
        $('notice').textContent = fresh.map(function (c) { return c.key + ' cleared at ' + hhmm(c.cleared) + ' (seen by ' + c.unit_names + ')'; }).join(' · ');
        $('notice').hidden = false;
        tone(true);
      }
      knownCleared = now;
    }).catch(function () { listsRev = -1; });
  }

  function render(st) {
    if (!st || st.version !== 1) return;
    skew = st.now - Date.now() / 1000;
    rw.state = st; rw.updates++;
    $('unit-list').innerHTML = st.units.map(unitHtml).join('');
    $('rip-list').innerHTML = st.rips.length ? st.rips.map(function (r) { return ripHtml(r, false); }).join('') : '<p class="none">none</p>';
    if (st.lists_rev !== listsRev) { listsRev = st.lists_rev; fetchLists(); }
    var unacked = st.rips.filter(function (r) { return !r.acknowledged; });
    var was = rw.alarm.active;
    rw.alarm.active = unacked.length > 0;
    rw.alarm.keys = unacked.map(function (r) { return r.key; });
    $('alarm').hidden = !rw.alarm.active;
    $('alarm').classList.toggle('blink', rw.alarm.active);
    $('alarm-text').textContent = rw.alarm.active ? 'NEW RIP ' + rw.alarm.keys.join(', ') + ' — ' + unacked[0].speed_m_s.toFixed(2) + ' m/s' : '';
    if (rw.alarm.active && !was) tone(false);

    var stale = st.units.filter(function (u) { return u.stale || u.link === 'down'; });
    $('stale').hidden = !stale.length;
    $('stale').textContent = stale.map(function (u) { return 'STALE ' + u.name + ': ' + (u.link === 'down' ? 'link down since ' + hhmm(u.link_since) : u.stale_reason); }).join(' · ');
    rw.stale = stale.map(function (u) { return u.name; });
    var worst = st.units.some(function (u) { return u.link === 'down' || u.link === 'connecting'; }) ? 'down' : st.units.some(function (u) { return u.link === 'noisy'; }) ? 'noisy' : 'ok';
    $('conn').className = 'badge ' + worst; $('conn').textContent = 'link ' + worst;
    fillSettings(st);
    drawDrones(st); drawRips(st); fit(st); fetchGrids(st);
    st.units.forEach(drawGridPicture);
  }

  /* ---- settings (only with ripwatch-base --settings-token-file) ---- */
  var setDirty = false, SET = ['threshold', 'window_s', 'min_area_px', 'persist_s', 'clear_s', 'alert_min_area_m2'];
  var form = $('settings-form');
  form.addEventListener('input', function () { setDirty = true; });
  $('set-unit').addEventListener('change', function () { setDirty = false; fillSettings(rw.state); });
  function fillSettings(st) {
    $('settings').hidden = !st.settings_write;
    if (!st.settings_write) return;
    var sel = $('set-unit'), names = st.units.map(function (u) { return u.name; });
    if (sel.options.length !== names.length) sel.innerHTML = names.map(function (n) { return '<option>' + esc(n) + '</option>'; }).join('');
    var u = st.units.filter(function (x) { return x.name === sel.value; })[0];
    if (setDirty || !u || !u.settings) return;
    SET.forEach(function (k) { form.elements[k].value = u.settings[k]; });
  }
  form.addEventListener('submit', function (ev) {
    ev.preventDefault();
    var body = new URLSearchParams({ unit: $('set-unit').value, token: form.elements.token.value });
    SET.forEach(function (k) { body.append(k, form.elements[k].value); });
    $('set-status').textContent = 'writing…';
    fetch('/api/settings', { method: 'POST', headers: { 'X-Ripwatch': '1' }, body: body })
      .then(function (r) { return r.text().then(function (t) { return [r.ok, t]; }); })
      .then(function (a) { $('set-status').textContent = a[0] ? 'applied' : a[1]; if (a[0]) setDirty = false; rw.settingsResult = a[0] ? 'applied' : a[1]; })
      .catch(function () { $('set-status').textContent = 'the station did not answer'; });
  });

  function tick() { $('clock').textContent = hhmm(now()); }
  setInterval(tick, 1000); tick();

  fetch('/api/config').then(function (r) { return r.json(); }).then(function (c) {
    rw.tiles = c.tiles;
    if (c.tiles) {
      L.tileLayer('/tiles/{z}/{x}/{y}', { minZoom: 0, maxZoom: 22, maxNativeZoom: c.tiles.maxzoom, minNativeZoom: c.tiles.minzoom, attribution: esc(c.tiles.name) }).addTo(map);
    } else {
      $('map').classList.add('plain');
      map.attributionControl.addAttribution('no base map: grid lines every <span id="gstep"></span> m');
    }
    drawGraticule();
  }).catch(function () { drawGraticule(); });
  map.on('moveend', function () { var g = document.getElementById('gstep'); if (g) g.textContent = $('grid-caption').dataset.step || ''; });

  fetch('/api/state').then(function (r) { return r.json(); }).then(render).catch(function () {});
  var es = new EventSource('/api/events');
  es.addEventListener('state', function (e) { rw.sse = 'open'; $('conn').dataset.sse = 'open'; render(JSON.parse(e.data)); });
  es.onerror = function () {
    rw.sse = 'lost';
    $('conn').className = 'badge down'; $('conn').textContent = 'station unreachable';
    $('stale').hidden = false; $('stale').textContent = 'STALE: this page lost the base station; retrying';
  };
})();
