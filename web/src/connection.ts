// The connection to the server: a WebSocket in a Web Worker (sender.worker.ts), so that
// rendering (and a headset's frame loop) cannot starve the inputs, which it sends at 90 Hz.
// Messages are typed by the protocol's schema (protocol.ts).
import type { ClientMessage, InputMessage, ServerMessage } from './protocol';

export interface ConnectionHandlers {
  open(): void;
  closed(reason: string): void;
  message(msg: ServerMessage): void;
}

export class Connection {
  private readonly worker: Worker;
  constructor(url: string, handlers: ConnectionHandlers, rate = 90) {
    this.worker = new Worker(new URL('./sender.worker.js', import.meta.url), { type: 'module' });
    this.worker.postMessage({ kind: 'connect', url, rate });
    this.worker.onmessage = (e: MessageEvent) => {
      const m = e.data;
      if (m.kind === 'open') handlers.open();
      if (m.kind === 'closed') handlers.closed(m.reason);
      if (m.kind === 'message') handlers.message(JSON.parse(m.text) as ServerMessage);
    };
  }
  // The latest input: the worker sends it every tick (with its own sequence number).
  input(message: InputMessage) { this.worker.postMessage({ kind: 'input', message }); }
  // A message sent once, now.
  send(message: ClientMessage) { this.worker.postMessage({ kind: 'send', message }); }
}
