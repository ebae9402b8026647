// The server's API (tools/graphrun/serve.cpp). Every request but a GET carries the
// session's token, which the server put in the page.

const token = document.querySelector('meta[name="mxr-token"]')?.content || '';

async function call(method, path, body) {
  const headers = { 'X-MXR-Token': token };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const res = await fetch(path, { method, headers, body: body === undefined ? undefined : body });
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    json = null;
  }
  return { ok: res.ok, status: res.status, text, json };
}

function failure(r) {
  return new Error((r.json && r.json.error) || `HTTP ${r.status}`);
}

export async function getSession() {
  const r = await call('GET', '/api/session');
  if (!r.ok) throw failure(r);
  return r.json;
}

export async function getNodes() {
  const r = await call('GET', '/api/nodes');
  if (!r.ok) throw failure(r);
  return r.json;
}

// The open file's text, or null when no file is open.
export async function getGraph() {
  const r = await call('GET', '/api/graph');
  if (r.status === 404) return null;
  if (!r.ok) throw failure(r);
  return r.text;
}

// Files under the open file's folder, relative to it: what an input path may name.
export async function getFiles() {
  const r = await call('GET', '/api/files');
  if (!r.ok) throw failure(r);
  return r.json.files;
}

export async function putGraph(doc, file) {
  const q = file ? `?file=${encodeURIComponent(file)}` : '';
  const r = await call('PUT', `/api/graph${q}`, JSON.stringify(doc));
  if (!r.ok) throw failure(r);
  return r.json;
}

// {errors, parts}: the loader's problems, and the nodes the graph:FILE types make.
export async function validate(doc) {
  const r = await call('POST', '/api/validate', JSON.stringify(doc));
  if (!r.ok) throw failure(r);
  return { errors: r.json.errors, parts: r.json.parts || {} };
}

export async function run(doc, overrides, frames) {
  const body = { graph: doc, set: overrides };
  if (frames > 0) body.frames = frames;
  const r = await call('POST', '/api/run', JSON.stringify(body));
  if (!r.ok) {
    const e = failure(r);
    e.errors = r.json && r.json.errors;
    throw e;
  }
  return r.json;
}

export async function stop() {
  const r = await call('POST', '/api/stop');
  if (!r.ok) throw failure(r);
  return r.json;
}

export function previewUrl(node, port, n) {
  return `/api/preview/${encodeURIComponent(node)}/${encodeURIComponent(port)}?n=${n}`;
}

export async function previewJson(node, port, n) {
  const res = await fetch(previewUrl(node, port, n));
  if (res.status === 204) return null;
  if (!res.ok) throw new Error(`HTTP ${res.status}`);
  return { type: res.headers.get('Content-Type') || '', seq: res.headers.get('X-MXR-Seq'), text: await res.text() };
}
