// A server path with the query a page passes on (its room, its token) and more: every page's
// fetches, models and WebSocket go through it.
export function withQuery(path: string, keep: Record<string, string | null>, more = ''): string {
  const q = [...Object.entries(keep).filter(([, v]) => v).map(([k, v]) => `${k}=${encodeURIComponent(v as string)}`), more]
    .filter((s) => s).join('&');
  return q ? `${path}?${q}` : path;
}
