// TypeTele WebXR client: streams both controllers' grip poses and buttons over a WebSocket.
// The message format comes from /protocol.json (typetele.devices.quest is its source of truth).
"use strict";

const statusEl = document.getElementById("status");
const show = (text) => { statusEl.textContent = text; };
let protocol = null;
let socket = null;
let seq = 0;
let lastSend = 0;

// The session token comes in this page's own URL (the one typetele prints); the socket presents it.
const token = new URLSearchParams(location.search).get("token");

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  const query = `?${protocol.token_param}=${encodeURIComponent(token)}`;
  socket = new WebSocket(`${scheme}//${location.host}${protocol.ws_path}${query}`);
  socket.onopen = () => socket.send(JSON.stringify({ type: "hello", version: protocol.version, agent: navigator.userAgent }));
  socket.onclose = (e) => {
    show(`disconnected${e.reason ? ` (${e.reason})` : ""}; retrying...`);
    setTimeout(connect, 1000);
  };
}

function buttonsOf(gamepad) {
  if (!gamepad) return null;
  const b = gamepad.buttons, ax = gamepad.axes;
  // xr-standard mapping: 0 trigger, 1 squeeze (grip), 4 A/X, 5 B/Y; axes 2, 3 thumbstick
  const v = (i) => (b[i] ? b[i].value : 0);
  const p = (i) => (b[i] ? b[i].pressed : false);
  return { trigger: v(0), grip: v(1), a: p(4), b: p(5), thumbstick: [ax[2] || 0, ax[3] || 0] };
}

function onFrame(time, frame) {
  const session = frame.session;
  session.requestAnimationFrame(onFrame);
  if (!socket || socket.readyState !== WebSocket.OPEN || time - lastSend < 1000 / protocol.send_hz) return;
  lastSend = time;
  const hands = { left: null, right: null };
  for (const source of session.inputSources) {
    if (!source.gripSpace || !(source.handedness in hands)) continue;
    const pose = frame.getPose(source.gripSpace, refSpace);
    if (!pose) continue;
    const p = pose.transform.position, q = pose.transform.orientation;
    hands[source.handedness] = { pos: [p.x, p.y, p.z], quat: [q.x, q.y, q.z, q.w], buttons: buttonsOf(source.gamepad) };
  }
  socket.send(JSON.stringify({ type: protocol.type, version: protocol.version, t: time / 1000, seq: seq++, hands }));
  if (seq % 30 === 0) show(`streaming: ${seq} frames; left ${hands.left ? "ok" : "-"}, right ${hands.right ? "ok" : "-"}`);
}

let refSpace = null;
async function enter(mode) {
  const session = await navigator.xr.requestSession(mode, { requiredFeatures: ["local-floor"] });
  const gl = document.createElement("canvas").getContext("webgl", { xrCompatible: true });
  await session.updateRenderState({ baseLayer: new XRWebGLLayer(session, gl) });
  refSpace = await session.requestReferenceSpace(protocol.reference_space);
  session.addEventListener("end", () => show("session ended"));
  session.requestAnimationFrame(onFrame);
}

async function main() {
  protocol = await (await fetch("protocol.json")).json();
  if (!token) { show("no session token: open the full URL typetele printed (it ends in ?token=...)"); return; }
  connect();
  if (!navigator.xr) { show("WebXR is not available (needs a headset browser and a secure context: https or localhost)"); return; }
  for (const [id, mode] of [["enter-vr", "immersive-vr"], ["enter-ar", "immersive-ar"]]) {
    const button = document.getElementById(id);
    if (await navigator.xr.isSessionSupported(mode)) {
      button.disabled = false;
      button.onclick = () => enter(mode).catch((e) => show(`could not start ${mode}: ${e}`));
    }
  }
  show(`ready (protocol v${protocol.version}); press Enter VR`);
}

main().catch((e) => show(`error: ${e}`));
