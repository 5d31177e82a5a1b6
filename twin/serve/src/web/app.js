// The remote testbed's page: plain JavaScript over the JSON API. The
// session is the HttpOnly cookie POST /api/login sets; requests that change
// something carry X-Twin-Request. Text from the server is always set with
// textContent, never parsed as HTML.
"use strict";

const $ = (id) => document.getElementById(id);
let me = null;
let selected = null;
let events = null;

async function api(path, options = {}) {
  const headers = Object.assign({ "X-Twin-Request": "1" }, options.headers || {});
  const r = await fetch(path, Object.assign({}, options, { headers, credentials: "same-origin" }));
  let body = null;
  const type = r.headers.get("Content-Type") || "";
  if (type.includes("application/json")) body = await r.json();
  if (!r.ok) {
    const e = new Error((body && body.message) || r.statusText);
    e.status = r.status;
    e.field = body && body.field;
    throw e;
  }
  return body;
}

function el(tag, text, cls) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = String(text);
  if (cls) e.className = cls;
  return e;
}

function badge(state) {
  return el("span", state, "badge state-" + state);
}

function num(x, digits) {
  return typeof x === "number" ? x.toFixed(digits) : "-";
}

function when(t) {
  return t ? new Date(t).toLocaleString() : "";
}

function show(id, on) {
  $(id).hidden = !on;
}

// --- session ---------------------------------------------------------------

async function start() {
  try {
    me = await api("/api/me");
  } catch (e) {
    me = null;
  }
  show("login", !me);
  show("app", !!me);
  show("whoami", !!me);
  if (!me) return;
  $("user-name").textContent = me.name;
  $("user-role").textContent = me.role;
  show("queue", me.role === "admin");
  await refresh();
  follow();
  const wanted = location.hash.slice(1);
  if (wanted) select(wanted);
}

$("login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  show("login-error", false);
  try {
    await api("/api/login", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ token: $("token").value.trim() }),
    });
    $("token").value = "";
    await start();
  } catch (e) {
    $("login-error").textContent = "Cannot log in: " + e.message;
    show("login-error", true);
  }
});

$("logout-button").addEventListener("click", async () => {
  await api("/api/logout", { method: "POST" });
  if (events) events.close();
  location.hash = "";
  location.reload();
});

// --- live updates ------------------------------------------------------------

let pollTimer = null;

function follow() {
  if (events) events.close();
  events = new EventSource("/api/events");
  events.addEventListener("state", (m) => {
    const e = JSON.parse(m.data);
    refresh();
    if (selected === e.id) select(e.id);
  });
  events.addEventListener("resync", () => { refresh(); if (selected) select(selected); });
  events.onopen = () => $("live").classList.remove("off");
  events.onerror = () => $("live").classList.add("off");
  // Polling as well, slowly: queue positions move without events of one's own.
  if (pollTimer) clearInterval(pollTimer);
  pollTimer = setInterval(() => { refresh(); if (selected) select(selected); }, 5000);
}

// --- the list and the queue --------------------------------------------------

let refreshing = false;

async function refresh() {
  if (refreshing) return;
  refreshing = true;
  try {
    const list = await api("/api/experiments");
    const body = $("experiments").querySelector("tbody");
    body.replaceChildren();
    for (const e of list.experiments) {
      const tr = el("tr");
      tr.dataset.id = e.id;
      if (e.id === selected) tr.classList.add("selected");
      tr.append(el("td", e.name));
      const st = el("td");
      st.append(badge(e.state));
      tr.append(st, el("td", e.queue_position || ""), el("td", when(e.submitted_at)), el("td", e.owner));
      tr.addEventListener("click", () => select(e.id));
      body.append(tr);
    }
    show("empty", list.experiments.length === 0);
    if (me && me.role === "admin") await refreshQueue();
  } catch (e) {
    if (e.status === 401) return start();
  } finally {
    refreshing = false;
  }
}

async function refreshQueue() {
  const q = await api("/api/queue");
  $("queue-counts").textContent =
    `${q.running} running (of ${q.workers} workers), ${q.queued} queued, ${q.verifying} verifying, ${q.submitted} waiting for verification`;
  const body = $("queue-table").querySelector("tbody");
  body.replaceChildren();
  for (const e of q.experiments) {
    const tr = el("tr");
    tr.append(el("td", e.queue_position || ""), el("td", e.name), el("td", e.owner));
    const st = el("td");
    st.append(badge(e.state));
    const act = el("td");
    const b = el("button", "Cancel");
    b.addEventListener("click", async (ev) => { ev.stopPropagation(); await cancel(e.id); });
    act.append(b);
    tr.append(st, act);
    tr.addEventListener("click", () => select(e.id));
    body.append(tr);
  }
}

async function cancel(id) {
  try {
    await api(`/api/experiments/${id}/cancel`, { method: "POST" });
  } catch (e) {
    alert(e.message);
  }
  refresh();
  if (selected === id) select(id);
}

// --- one experiment ------------------------------------------------------------

function kv(pairs) {
  const dl = el("dl", null, "kv");
  for (const [k, v] of pairs) dl.append(el("dt", k), el("dd", v));
  return dl;
}

let shownVideo = null;

async function select(id) {
  selected = id;
  location.hash = id;
  for (const tr of document.querySelectorAll("#experiments tbody tr")) {
    tr.classList.toggle("selected", tr.dataset.id === id);
  }
  let d;
  try {
    d = await api(`/api/experiments/${id}`);
  } catch (e) {
    return;
  }
  if (selected !== id) return;
  show("detail", true);
  $("detail-name").textContent = d.name;
  const st = $("detail-state");
  st.textContent = d.state;
  st.className = "badge state-" + d.state;
  $("detail-id").textContent = d.id;
  const s = d.settings;
  $("detail-settings").textContent =
    `${s.kind} ${s.main}, ${s.robots} robots, ${s.duration_s} s, rps ${s.api}, barriers ${s.barriers ? "on" : "off"}` +
    (s.files.length ? `, files ${s.files.join(", ")}` : "");
  $("detail-reason").textContent = d.reason || "";
  show("detail-reason", !!d.reason);
  $("detail-queue").textContent = d.queue_position ? `Place in the queue: ${d.queue_position}` : "";
  show("detail-queue", !!d.queue_position);
  show("cancel-button", !["done", "failed", "rejected", "cancelled"].includes(d.state));
  $("cancel-button").onclick = () => cancel(d.id);

  const ol = $("transitions");
  ol.replaceChildren();
  for (const t of d.transitions) {
    const li = el("li");
    li.append(badge(t.to), document.createTextNode(" " + when(t.at) + (t.reason ? " — " + t.reason : "")));
    ol.append(li);
  }

  const v = $("verdict");
  v.replaceChildren();
  if (d.verdict) {
    const x = d.verdict;
    v.append(kv([
      ["decision", x.accepted ? "accepted" : "rejected"],
      ["runs", x.runs],
      ["may run without barriers", x.may_run_without_barriers ? "yes" : "no"],
      ["E[D] (J)", num(x.expected_damage_j, 6)],
      ["E[S]", num(x.expected_safety_score, 3)],
      ["outside boundaries / run", num(x.outside_boundaries_per_run, 1)],
      ["too close / run", num(x.too_close_per_run, 1)],
    ]));
    for (const r of x.rejections.concat(x.verification_reasons)) v.append(el("p", r, "hint"));
  } else {
    v.append(el("p", "Not verified yet.", "hint"));
  }

  const files = d.files.map((f) => f.path);
  const video = $("video");
  const hasVideo = files.includes("result/run.mp4");
  if (hasVideo) {
    const src = `/api/experiments/${d.id}/files/result/run.mp4`;
    if (shownVideo !== src) {
      video.src = src;
      shownVideo = src;
    }
  } else if (shownVideo) {
    video.removeAttribute("src");
    video.load();
    shownVideo = null;
  }
  show("video", hasVideo);
  show("no-video", !hasVideo);

  const sum = $("summary");
  sum.replaceChildren();
  const o = d.outcome;
  if (o) {
    const c = o.checks || {};
    sum.append(kv([
      ["damage D (J)", num(o.damage_j, 6)],
      ["safety S", num(o.safety_score, 3)],
      ["steps", o.steps],
      ["closest pair (m)", num(o.min_pair_distance_m, 4)],
      ["outside boundaries (steps)", c.outside_boundaries_steps],
      ["too close (steps)", c.too_close_steps],
      ["actuator limits (steps)", c.actuator_limit_steps],
      ["checks", o.verdict || ""],
      ["script", o.script ? `${o.script.message} (${o.script.iterations} iterations)` : "-"],
    ]));
    const t = el("table", null, "robots");
    const head = el("tr");
    head.append(el("th", "robot"), el("th", "D_i (J)"), el("th", "s_i"));
    t.append(head);
    for (const r of o.robots || []) {
      const tr = el("tr");
      tr.append(el("td", r.id), el("td", num(r.damage_j, 6)), el("td", num(r.safety_score, 3)));
      t.append(tr);
    }
    sum.append(t);
  } else {
    sum.append(el("p", "No results yet.", "hint"));
  }

  const ul = $("files");
  ul.replaceChildren();
  for (const f of d.files) {
    const li = el("li");
    const a = el("a", f.path);
    a.href = f.url;
    a.setAttribute("download", f.path.split("/").pop());
    li.append(a, document.createTextNode(` (${f.bytes} bytes)`));
    ul.append(li);
  }
  const archive = $("archive");
  archive.href = `/api/experiments/${d.id}/archive`;
  show("archive", d.files.length > 0);
}

// --- upload ----------------------------------------------------------------

$("upload-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  show("upload-error", false);
  for (const x of document.querySelectorAll(".invalid")) x.classList.remove("invalid");
  const main = $("main-file").files[0];
  if (!main) return;
  const form = new FormData();
  const isScene = main.name.endsWith(".toml");
  form.append(isScene ? "scene" : "script", main, main.name);
  for (const f of $("extra-files").files) form.append("files", f, f.name);
  if (!isScene) {
    form.append("robots", $("robots").value);
    form.append("duration_s", $("duration").value);
    if ($("api").value) form.append("api", $("api").value);
    form.append("barriers", $("barriers").value);
  }
  if ($("name").value.trim()) form.append("name", $("name").value.trim());
  $("submit-button").disabled = true;
  try {
    const e = await api("/api/experiments", { method: "POST", body: form });
    $("upload-form").reset();
    await refresh();
    select(e.id);
  } catch (e) {
    $("upload-error").textContent = (e.field ? e.field + ": " : "") + e.message;
    show("upload-error", true);
    const input = { robots: "robots", duration_s: "duration", api: "api", barriers: "barriers",
                    script: "main-file", scene: "main-file", files: "extra-files", name: "name" }[e.field];
    if (input) $(input).classList.add("invalid");
  } finally {
    $("submit-button").disabled = false;
  }
});

start();
