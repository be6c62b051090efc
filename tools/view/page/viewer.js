// flexvo's viewer: the run's document (tools/view/run_view.h) drawn with three.js r111.
// Sources: inline (<script id="flexvo-data">, flexvo view --export) or api/run; a live run adds
// Server-Sent Events (api/events: frame, keyframe, end) and the keyframes' points by range
// (api/cloud). World axes as flexvo's (camera convention: x right, y down, z forward).
(function () {
  'use strict';

  var S = {
    doc: null, frames: [], gt: null, keyframes: [], cams: [],
    count: 0, capacity: 0, xyz: new Float32Array(0), intensity: new Uint8Array(0),
    colour: 'intensity', flex: 1, current: -1, follow: true,
    live: false, liveEvents: 0, ended: null, synced: false, dropped: 0, ready: false, depthScale: 0
  };

  var scene = new THREE.Scene();
  scene.background = new THREE.Color(0x111111);
  var host = document.getElementById('scene');
  var renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  host.appendChild(renderer.domElement);
  var camera = new THREE.PerspectiveCamera(50, 1, 0.01, 5000);
  camera.up.set(0, -1, 0);
  var controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.addEventListener('change', render);

  var cloudGeometry = new THREE.BufferGeometry();
  var cloudMaterial = new THREE.PointsMaterial({ size: 2, sizeAttenuation: false,
                                                 vertexColors: THREE.VertexColors });
  var cloud = new THREE.Points(cloudGeometry, cloudMaterial);
  cloud.frustumCulled = false;
  scene.add(cloud);
  var estLine = line(0xff8c1a), gtLine = line(0x33cc33);
  var rigs = new THREE.Group(), currentRig = new THREE.Group();
  scene.add(rigs);
  scene.add(currentRig);

  function line(colour) {
    var l = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: colour }));
    l.frustumCulled = false;
    scene.add(l);
    return l;
  }

  function $(id) { return document.getElementById(id); }

  var pending = false;
  function render() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; draw(); });
  }
  function draw() { renderer.render(scene, camera); }

  function resize() {
    var w = host.clientWidth || 640, h = host.clientHeight || 480;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    render();
  }
  window.addEventListener('resize', resize);

  // ---- poses --------------------------------------------------------------------------------
  function quat(p) { return new THREE.Quaternion(p[3], p[4], p[5], p[6]); }
  function vec(p) { return new THREE.Vector3(p[0], p[1], p[2]); }
  function matrix(p) { return new THREE.Matrix4().compose(vec(p), quat(p), new THREE.Vector3(1, 1, 1)); }

  // rig_from_cam with its flex from rest scaled by k: the rotation's angle and the
  // translation's offset (rest -> estimate) times k.
  function flexed(cam, k) {
    var qr = quat(cam.rest), qe = quat(cam.est);
    var d = qe.clone().multiply(qr.clone().inverse());
    if (d.w < 0) { d.x = -d.x; d.y = -d.y; d.z = -d.z; d.w = -d.w; }
    var angle = 2 * Math.acos(Math.min(1, d.w)), s = Math.sin(angle / 2);
    var q = qr.clone();
    if (s > 1e-12) {
      var axis = new THREE.Vector3(d.x / s, d.y / s, d.z / s);
      q = new THREE.Quaternion().setFromAxisAngle(axis, angle * k).multiply(qr);
    }
    var t = vec(cam.rest).add(vec(cam.est).sub(vec(cam.rest)).multiplyScalar(k));
    return new THREE.Matrix4().compose(t, q, new THREE.Vector3(1, 1, 1));
  }

  // ---- the rig: one frustum per camera, the cameras joined --------------------------------
  var frustumDepth = 0.3;
  function rigObject(kf, colour) {
    var cams = S.doc.rig.cameras, pts = [], centres = [];
    for (var c = 0; c < kf.cams.length && c < cams.length; ++c) {
      var K = cams[c], m = flexed(kf.cams[c], S.flex), z = frustumDepth;
      var corner = function (u, v) {
        return new THREE.Vector3((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z).applyMatrix4(m);
      };
      var o = new THREE.Vector3().applyMatrix4(m);
      var a = corner(0, 0), b = corner(K.width, 0), cc = corner(K.width, K.height), d = corner(0, K.height);
      pts.push(o, a, o, b, o, cc, o, d, a, b, b, cc, cc, d, d, a);
      centres.push(o);
    }
    for (var i = 1; i < centres.length; ++i) pts.push(centres[i - 1], centres[i]);
    var g = new THREE.BufferGeometry().setFromPoints(pts);
    var obj = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: colour }));
    obj.applyMatrix(matrix(kf.p));
    return obj;
  }

  function clearGroup(g) {
    while (g.children.length) {
      var c = g.children.pop();
      c.geometry.dispose();
      c.material.dispose();
    }
  }

  function rebuildRigs() {
    clearGroup(rigs);
    if (!S.doc) return;
    for (var i = 0; i < S.keyframes.length; ++i)
      if (S.keyframes[i].frame <= frameAt(S.current)) rigs.add(rigObject(S.keyframes[i], 0x66ccff));
    rigs.visible = $('show-rigs').checked;
    clearGroup(currentRig);
    var f = S.frames[S.current], kf = keyframeAt(S.current);
    if (f && kf) currentRig.add(rigObject({ p: f.p, cams: kf.cams }, 0xffee33));
  }

  // ---- cloud -------------------------------------------------------------------------------
  function addPoints(xyz, intensity) {
    var n = intensity.length;
    if (S.count + n > S.capacity) {
      var cap = Math.max(1024, (S.count + n) * 2);
      var nx = new Float32Array(cap * 3), ni = new Uint8Array(cap);
      nx.set(S.xyz.subarray(0, S.count * 3));
      ni.set(S.intensity.subarray(0, S.count));
      S.xyz = nx; S.intensity = ni; S.capacity = cap;
      cloudGeometry.setAttribute('position', new THREE.BufferAttribute(S.xyz, 3));
      cloudGeometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(cap * 3), 3));
    }
    S.xyz.set(xyz, S.count * 3);
    S.intensity.set(intensity, S.count);
    var from = S.count;
    S.count += n;
    colourPoints(from, S.count);
    cloudGeometry.attributes.position.needsUpdate = true;
  }

  // The keyframe a point belongs to (keyframes hold consecutive ranges of the cloud).
  function originOf(i) {
    for (var k = 0; k < S.keyframes.length; ++k) {
      var r = S.keyframes[k].points;
      if (i >= r[0] && i < r[1]) return S.keyframes[k].p;
    }
    return null;
  }

  // Depth: distance to the keyframe that made the point, near red -> far blue.
  function colourPoints(from, to) {
    var col = cloudGeometry.attributes.color;
    if (!col) return;
    var a = col.array, origin = null, end = -1, k = 0;
    if (S.colour === 'depth' && !S.depthScale) {
      var sum = 0, m = 0;
      for (var j = from; j < to && m < 5000; j += Math.max(1, Math.floor((to - from) / 5000)), ++m) {
        var p0 = originOf(j) || [0, 0, 0];
        sum += Math.hypot(S.xyz[3 * j] - p0[0], S.xyz[3 * j + 1] - p0[1], S.xyz[3 * j + 2] - p0[2]);
      }
      S.depthScale = m ? 2 * sum / m : 1;
    }
    for (var i = from; i < to; ++i) {
      if (S.colour === 'intensity') {
        var g = S.intensity[i] / 255;
        a[3 * i] = a[3 * i + 1] = a[3 * i + 2] = g;
        continue;
      }
      if (i >= end) {
        origin = null;
        for (k = 0; k < S.keyframes.length; ++k) {
          var r = S.keyframes[k].points;
          if (i >= r[0] && i < r[1]) { origin = S.keyframes[k].p; end = r[1]; break; }
        }
        if (!origin) { origin = [0, 0, 0]; end = i + 1; }
      }
      var d = Math.hypot(S.xyz[3 * i] - origin[0], S.xyz[3 * i + 1] - origin[1], S.xyz[3 * i + 2] - origin[2]);
      var c = new THREE.Color().setHSL(0.66 * Math.min(1, d / S.depthScale), 1, 0.5);
      a[3 * i] = c.r; a[3 * i + 1] = c.g; a[3 * i + 2] = c.b;
    }
    col.needsUpdate = true;
  }

  function decodeBase64(text) {
    var bin = atob(text), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }

  // The server's point layout: n float triples, then n intensity bytes.
  function addPointBuffer(buffer) {
    var n = buffer.byteLength / 13;
    if (n !== Math.floor(n)) throw new Error('cloud: ' + buffer.byteLength + ' bytes is no whole number of points');
    addPoints(new Float32Array(buffer, 0, 3 * n), new Uint8Array(buffer, 12 * n, n));
  }

  var cloudChain = Promise.resolve();
  // Points arrive in order: every step waits for the one before (a failed one is logged).
  function chainCloud(step) {
    cloudChain = cloudChain.then(step).catch(function (e) { console.error(String(e)); });
    return cloudChain;
  }
  function fetchPointsTo(end) {
    if (end <= S.count) return null;
    return fetch('api/cloud?from=' + S.count + '&to=' + end).then(function (r) {
      if (!r.ok) throw new Error('api/cloud: HTTP ' + r.status);
      return r.arrayBuffer();
    }).then(function (b) { addPointBuffer(b); updateView(); });
  }
  function fetchCloudTo(end) { return chainCloud(function () { return fetchPointsTo(end); }); }

  // ---- timeline, panels --------------------------------------------------------------------
  function frameAt(i) { return S.frames[i] ? S.frames[i].frame : -1; }
  function keyframeAt(i) {
    var f = frameAt(i), best = null;
    for (var k = 0; k < S.keyframes.length; ++k) if (S.keyframes[k].frame <= f) best = S.keyframes[k];
    return best;
  }

  function setLine(l, poses, n) {
    var pts = [];
    for (var i = 0; i < n && i < poses.length; ++i) pts.push(vec(poses[i]));
    l.geometry.dispose();
    l.geometry = new THREE.BufferGeometry().setFromPoints(pts);
  }

  function fmt(v, digits) { return v === null || v === undefined ? '-' : Number(v).toFixed(digits); }

  function updatePanels() {
    var f = S.frames[S.current];
    $('frame-label').textContent = f ? f.frame + ' (' + (S.current + 1) + '/' + S.frames.length + ')' : '-';
    var rows = [];
    if (f) {
      rows.push(['timestamp', fmt(f.t, 3) + ' s'], ['status', f.status], ['keyframe', f.keyframe ? 'yes' : 'no'],
                ['ms', fmt(f.ms, 1)], ['LM iterations', f.iterations === null ? '-' : f.iterations],
                ['residual RMS', fmt(f.residual_rms, 3)], ['valid share', fmt(f.valid_share, 3)],
                ['position', f.p.slice(0, 3).map(function (v) { return v.toFixed(3); }).join(', ')]);
    }
    $('frame-table').innerHTML = rows.map(function (r) {
      return '<tr><td>' + r[0] + '</td><td class="num">' + r[1] + '</td></tr>';
    }).join('');
    var names = S.doc ? S.doc.param_names : [];
    $('params-table').innerHTML = !f ? '' : names.map(function (n, i) {
      var s = f.sigma ? ' &plusmn; ' + fmt(f.sigma[i], 4) : '';
      return '<tr><td>' + n + '</td><td class="num">' + fmt(f.params[i], 4) + s + '</td></tr>';
    }).join('') || '<tr><td>(rigid: none)</td></tr>';
    var kf = keyframeAt(S.current), images = $('images');
    $('kf-label').textContent = kf ? '(keyframe of frame ' + kf.frame + ')' : '';
    var want = kf ? kf.images.join('|') : '';
    if (images.dataset.shown !== want) {
      images.dataset.shown = want;
      images.innerHTML = '';
      (kf ? kf.images : []).forEach(function (src, c) {
        var img = document.createElement('img');
        img.alt = 'camera ' + c;
        img.src = src;
        images.appendChild(img);
      });
    }
  }

  function visiblePoints() {
    var f = frameAt(S.current), n = 0;
    for (var k = 0; k < S.keyframes.length; ++k)
      if (S.keyframes[k].frame <= f) n = Math.max(n, S.keyframes[k].points[1]);
    return Math.min(n, S.count);
  }

  function updateView() {
    var t = $('timeline');
    t.max = Math.max(0, S.frames.length - 1);
    if (S.follow) S.current = S.frames.length - 1;
    t.value = S.current;
    setLine(estLine, S.frames.map(function (f) { return f.p; }), S.current + 1);
    if (S.gt) setLine(gtLine, S.gt, S.current + 1);
    gtLine.visible = !!S.gt && $('show-gt').checked;
    cloudGeometry.setDrawRange(0, visiblePoints());
    rebuildRigs();
    updatePanels();
    updateStatus();
    render();
  }

  function updateStatus() {
    var last = S.frames[S.frames.length - 1];
    $('flexvo-status').textContent = JSON.stringify({
      ready: S.ready, points: S.count, poses: S.frames.length, gt_poses: S.gt ? S.gt.length : 0,
      keyframes: S.keyframes.length, drawn_points: cloudGeometry.drawRange.count === Infinity ? 0 : cloudGeometry.drawRange.count,
      live: S.live, live_events: S.liveEvents, ended: S.ended, synced: S.synced, dropped: S.dropped,
      last_frame: last ? last.frame : null, last_position: last ? last.p.slice(0, 3) : null,
      errors: window.flexvoErrors.length, error_messages: window.flexvoErrors.slice(0, 3)
    });
  }

  // Where to look from: behind and above the middle of the trajectory and the central part of
  // the cloud (5th to 95th percentile per axis: far outliers would move it).
  function frameScene() {
    var box = new THREE.Box3();
    S.frames.forEach(function (f) { box.expandByPoint(vec(f.p)); });
    if (S.count > 0) {
      var axes = [[], [], []], step = Math.max(1, Math.floor(S.count / 20000));
      for (var i = 0; i < S.count; i += step) for (var a = 0; a < 3; ++a) axes[a].push(S.xyz[3 * i + a]);
      var lo = [], hi = [];
      axes.forEach(function (v, a) {
        v.sort(function (x, y) { return x - y; });
        lo[a] = v[Math.floor(v.length * 0.05)]; hi[a] = v[Math.floor(v.length * 0.95)];
      });
      box.expandByPoint(new THREE.Vector3(lo[0], lo[1], lo[2]));
      box.expandByPoint(new THREE.Vector3(hi[0], hi[1], hi[2]));
    }
    if (box.isEmpty()) box.set(new THREE.Vector3(-1, -1, -1), new THREE.Vector3(1, 1, 1));
    var centre = box.getCenter(new THREE.Vector3()), size = Math.max(1, box.getSize(new THREE.Vector3()).length());
    frustumDepth = Math.max(0.05, size * 0.02);
    camera.position.set(centre.x, centre.y - 0.6 * size, centre.z - 0.8 * size);
    camera.near = size * 1e-3;
    camera.far = size * 50;
    camera.updateProjectionMatrix();
    controls.target.copy(centre);
    controls.update();
  }

  // ---- loading -----------------------------------------------------------------------------
  function load(doc) {
    S.doc = doc;
    S.frames = doc.frames.slice();
    S.gt = doc.gt ? doc.gt.slice() : null;
    S.keyframes = doc.keyframes.slice();
    S.live = !!doc.live;
    $('title').textContent = 'flexvo view: ' + doc.name;
    document.title = 'flexvo view: ' + doc.name;
    if (doc.cloud.data) addPointBuffer(decodeBase64(doc.cloud.data));
  }

  // Settings from the address's #fragment (a link to a view): colour=depth, flex=K,
  // points=SIZE, rigs=0, gt=0.
  function applyFragment() {
    location.hash.replace(/^#/, '').split('&').forEach(function (kv) {
      var p = kv.split('='), v = decodeURIComponent(p[1] || '');
      if (p[0] === 'colour' && (v === 'depth' || v === 'intensity')) {
        S.colour = v;
        document.querySelector('input[name=colour][value=' + v + ']').checked = true;
      } else if (p[0] === 'flex' && Number(v) >= 1) {
        S.flex = Number(v);
        $('flex').value = v;
        $('flex-value').textContent = v;
      } else if (p[0] === 'points' && Number(v) >= 1) {
        cloudMaterial.size = Number(v);
        $('point-size').value = v;
      } else if (p[0] === 'rigs' || p[0] === 'gt') {
        $(p[0] === 'rigs' ? 'show-rigs' : 'show-gt').checked = v !== '0';
      }
    });
  }

  function start() {
    applyFragment();
    colourPoints(0, S.count);
    resize();
    frameScene();
    S.ready = true;
    updateView();
    draw();
  }

  function onFrame(f) {
    var last = S.frames[S.frames.length - 1];
    if (last && f.frame <= last.frame) return;
    S.frames.push(f);
    if (S.gt) S.gt.push(S.gt[S.gt.length - 1]);  // no ground truth live: hold the last pose
  }

  // A keyframe's event brings its points (cloud: base64) when they follow those the page holds;
  // after dropped events the page fetches the gap while the run goes on.
  function onKeyframe(k) {
    for (var i = 0; i < S.keyframes.length; ++i) if (S.keyframes[i].frame === k.frame) return;
    S.keyframes.push(k);
    var cloud = k.cloud;
    delete k.cloud;
    chainCloud(function () {
      if (cloud === undefined || k.points[0] !== S.count) return fetchPointsTo(k.points[1]);
      addPointBuffer(decodeBase64(cloud));
      return null;
    });
  }

  // Live events come at the run's frame rate: the view follows once a second, so that a
  // browser drawing in software (no GPU, as in CI) takes little of the run's CPU.
  var liveTimer = null;
  function liveUpdate() {
    if (liveTimer !== null) return;
    liveTimer = setTimeout(function () { liveTimer = null; updateView(); }, 1000);
  }

  // onOpen runs once, when the stream is open: the server has then registered this page, so
  // every event after that moment reaches it (or at once if the stream cannot open).
  function listen(buffered, onOpen) {
    var es = new EventSource('api/events');
    var opened = function () { if (onOpen) { var f = onOpen; onOpen = null; f(); } };
    es.onopen = opened;
    var handle = function (kind, data) {
      S.liveEvents++;
      if (!S.ready) { buffered.push([kind, data]); return; }
      if (kind === 'frame') onFrame(data);
      else if (kind === 'keyframe') onKeyframe(data);
      else if (kind === 'end') {
        S.ended = data.stopped;
        S.dropped = data.dropped;
        es.close();
        $('live').textContent = 'run ' + data.stopped + ' (' + data.frames + ' frames)';
        // Synced: every frame and point the run wrote is here (the server is gone now).
        chainCloud(function () { S.synced = S.count === data.points; updateView(); });
      }
      liveUpdate();
    };
    ['frame', 'keyframe', 'end'].forEach(function (kind) {
      es.addEventListener(kind, function (e) { handle(kind, JSON.parse(e.data)); });
    });
    es.onerror = function () {
      opened();
      if (S.ended === null && es.readyState === EventSource.CLOSED) $('live').textContent = 'connection to the run lost';
    };
    return handle;
  }

  $('timeline').addEventListener('input', function () {
    S.current = Number(this.value);
    S.follow = S.current === S.frames.length - 1;
    updateView();
  });
  $('flex').addEventListener('input', function () {
    S.flex = Number(this.value);
    $('flex-value').textContent = S.flex;
    rebuildRigs();
    render();
  });
  $('point-size').addEventListener('input', function () { cloudMaterial.size = Number(this.value); render(); });
  $('show-gt').addEventListener('change', updateView);
  $('show-rigs').addEventListener('change', updateView);
  Array.prototype.forEach.call(document.getElementsByName('colour'), function (r) {
    r.addEventListener('change', function () {
      S.colour = this.value;
      colourPoints(0, S.count);
      render();
    });
  });

  var inline = $('flexvo-data');
  if (inline) {
    load(JSON.parse(inline.textContent));
    start();
    return;
  }
  // Live: the event stream first, and once it is open (the server publishes to this page from
  // then on) the run as it is on disk; events the document already holds are skipped, so none
  // falls between the two. (Fetching the run before the stream was open lost the frames written
  // in between: a page one pose short under load.)
  var buffered = [], handle = null;
  if (window.flexvoLive) {
    handle = listen(buffered, loadRun);
    $('live').textContent = 'live: the run is going on';
  } else {
    loadRun();
  }
  function loadRun() {
    fetch('api/run').then(function (r) {
      if (!r.ok) return r.text().then(function (t) { throw new Error('api/run: ' + t); });
      return r.json();
    }).then(function (doc) {
      load(doc);
      return fetchCloudTo(doc.cloud.count).then(function () {
        start();
        buffered.forEach(function (e) { handle(e[0], e[1]); });
        buffered.length = 0;
      });
    }).catch(function (e) { console.error(String(e)); updateStatus(); });
  }
})();
