// The service's JSON API, as the page uses it: every request carries the bearer token (kept in
// sessionStorage, never in a URL); a 401 asks for a token and retries. The event stream is read
// with fetch() (EventSource cannot send an Authorization header) and parsed here, resuming with
// Last-Event-ID after a broken connection.

const TOKEN_KEY = 'ehatune.token';

/** An error answer of the API: {status, code, message, path}. */
export class ApiError extends Error {
  constructor(status, code, message, path) {
    super(message);
    this.status = status;
    this.code = code;
    this.path = path ?? '';
  }
}

let askToken = null; // () => Promise<string>, set by the page
let tokenNeeded = false;

/** The function that shows the token prompt and resolves with what was entered. */
export function onTokenNeeded(ask) {
  askToken = ask;
}

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) ?? '';
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

/** Whether the service has asked for a token in this tab. */
export function usesToken() {
  return tokenNeeded || token() !== '';
}

function headers(extra = {}) {
  const h = { Accept: 'application/json', ...extra };
  const t = token();
  if (t) h.Authorization = `Bearer ${t}`;
  return h;
}

async function errorOf(res) {
  let body = null;
  try {
    body = await res.json();
  } catch {
    // not JSON
  }
  const e = body?.error;
  return new ApiError(res.status, e?.code ?? `http_${res.status}`,
    e?.message ?? `${res.status} ${res.statusText}`, e?.path ?? '');
}

/**
 * One request: resolves with the Response (2xx/304), or throws ApiError. 401 and 403 bring the
 * token prompt back and the request is sent again with the new token.
 */
export async function request(path, { method = 'GET', body, headers: extra, signal } = {}) {
  for (;;) {
    const init = { method, headers: headers(extra), signal, cache: 'no-cache' };
    if (body !== undefined) {
      init.body = typeof body === 'string' ? body : JSON.stringify(body);
      init.headers['Content-Type'] = 'application/json';
    }
    const res = await fetch(path, init);
    if ((res.status === 401 || res.status === 403) && askToken) {
      tokenNeeded = true;
      const err = await errorOf(res);
      setToken('');
      setToken(await askToken(res.status === 403 ? 'That token is not valid here.' : err.message));
      continue;
    }
    if (!res.ok) throw await errorOf(res);
    return res;
  }
}

export async function getJson(path, options) {
  return (await request(path, options)).json();
}

export async function postJson(path, body, options = {}) {
  return (await request(path, { ...options, method: 'POST', body })).json();
}

/** A random Idempotency-Key (crypto.getRandomValues works outside secure contexts too). */
export function newIdempotencyKey() {
  const bytes = crypto.getRandomValues(new Uint8Array(16));
  return 'ui-' + Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join('');
}

/**
 * Follows /v1/jobs/{id}/events from iteration `since`: calls onIteration(entry) for each
 * `iteration` event and onEnd(job) for `end`, then resolves. A broken connection is retried
 * (after 1 s, growing to 10 s) with Last-Event-ID set to the last iteration seen; abort `signal`
 * to stop. onState('live' | 'reconnecting') tells the page.
 */
export async function followEvents(id, since, { onIteration, onEnd, onState, signal }) {
  let last = since;
  let delay = 1000;
  while (!signal?.aborted) {
    try {
      const res = await request(`/v1/jobs/${encodeURIComponent(id)}/events`, {
        headers: { Accept: 'text/event-stream', 'Last-Event-ID': String(last) },
        signal,
      });
      onState?.('live');
      delay = 1000;
      const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
      let buffer = '';
      let event = { type: 'message', data: [], id: null };
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        // Whole lines of this chunk at once (linear in the stream's size); "\r\n" ends a line too.
        const lines = (buffer + value).split('\n');
        buffer = lines.pop();
        for (const raw of lines) {
          const line = raw.endsWith('\r') ? raw.slice(0, -1) : raw;
          if (line === '') {
            // Dispatch (the SSE rules: an event without data is dropped).
            if (event.id !== null) last = Number(event.id);
            if (event.data.length > 0) {
              const data = JSON.parse(event.data.join('\n'));
              if (event.type === 'iteration') onIteration?.(data);
              if (event.type === 'end') {
                onEnd?.(data);
                await reader.cancel();
                return;
              }
            }
            event = { type: 'message', data: [], id: null };
            continue;
          }
          if (line.startsWith(':')) continue; // comment (keep-alive)
          const colon = line.indexOf(':');
          const field = colon < 0 ? line : line.slice(0, colon);
          let val = colon < 0 ? '' : line.slice(colon + 1);
          if (val.startsWith(' ')) val = val.slice(1);
          if (field === 'event') event.type = val;
          else if (field === 'data') event.data.push(val);
          else if (field === 'id') event.id = val;
        }
      }
    } catch (e) {
      if (signal?.aborted) return;
      if (e instanceof ApiError && e.status < 500 && e.status !== 429) throw e;
    }
    if (signal?.aborted) return;
    onState?.('reconnecting');
    await new Promise((resolve) => setTimeout(resolve, delay));
    delay = Math.min(delay * 2, 10000);
  }
}

/** Saves `text` as a file named `name` (the page fetched it with the token). */
export function saveFile(name, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
