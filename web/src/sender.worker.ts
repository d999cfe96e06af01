// The connection to the server, off the render thread. Each input goes out as it comes from the
// frame loop, stamped with the time it leaves (`t`: the server puts it in the tick nearest that
// time); when none has come for a tick (rendering can starve the main thread), the last one goes
// out again, so the server hears from the operator at least at the tick rate.
// Main -> worker: {kind: 'connect', url, rate} | {kind: 'input', message} | {kind: 'send', message}.
// Worker -> main: {kind: 'open'} | {kind: 'closed', reason} | {kind: 'message', text}.
const worker = self as unknown as { postMessage(m: unknown): void; onmessage: ((e: MessageEvent) => void) | null };

let socket: WebSocket | null = null;
let latest: Record<string, unknown> | null = null;
let seq = 0;
let timer: ReturnType<typeof setInterval> | null = null;
let url = '';
let rate = 90;
let sentAt = 0;

function send() {
  if (!socket || socket.readyState !== WebSocket.OPEN || !latest) return;
  seq += 1;
  sentAt = performance.now();
  socket.send(JSON.stringify({ ...latest, seq, t: sentAt / 1000 }));
}

function connect() {
  socket = new WebSocket(url);
  socket.onopen = () => worker.postMessage({ kind: 'open' });
  socket.onmessage = (e) => worker.postMessage({ kind: 'message', text: e.data });
  socket.onclose = (e) => {
    worker.postMessage({ kind: 'closed', reason: e.reason || `code ${e.code}` });
    socket = null;
    setTimeout(connect, 1000);  // the server may restart: keep trying
  };
}

worker.onmessage = (e: MessageEvent) => {
  const m = e.data;
  if (m.kind === 'connect') {
    url = m.url;
    rate = m.rate ?? 90;
    connect();
    if (timer) clearInterval(timer);
    timer = setInterval(() => {
      if (performance.now() - sentAt >= 1000 / rate - 1) send();
    }, 1000 / rate);
  } else if (m.kind === 'input') {
    latest = m.message;
    send();
  } else if (m.kind === 'send' && socket && socket.readyState === WebSocket.OPEN) {
    socket.send(JSON.stringify(m.message));
  }
};
