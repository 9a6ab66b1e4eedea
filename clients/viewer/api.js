// The page's calls to cast-server (docs/API.md). The bearer token, when the server has one, is
// entered in the page, kept in sessionStorage (this tab only) and sent with every call.

const TOKEN_KEY = "cast.token";

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

async function get(path) {
  const headers = {};
  if (token()) headers.Authorization = "Bearer " + token();
  const response = await fetch(path, { headers });
  const text = await response.text();
  if (!response.ok) {
    let error = null;
    try {
      error = JSON.parse(text).error;
    } catch {
      error = null;
    }
    const where = error && error.path ? " at " + error.path : "";
    const message = error ? error.message + where : text.slice(0, 200);
    const failure = new Error(`${path.split("?")[0]}: ${response.status} ${message}`);
    failure.status = response.status;
    throw failure;
  }
  return text;
}

/** GET `path` (under the server's root) as JSON; throws an Error carrying the API's message. */
export async function getJson(path) {
  return JSON.parse(await get(path));
}

/** GET `path` as text (CSV); throws as getJson. */
export const getText = get;

/** Times in batches of `batch` (the endpoints cap how many one request takes). */
export async function batched(times, batch, fetchBatch) {
  const out = [];
  for (let i = 0; i < times.length; i += batch) {
    out.push(...(await fetchBatch(times.slice(i, i + batch))));
  }
  return out;
}

export function timesParameter(times) {
  return times.map((t) => String(t)).join(",");
}
