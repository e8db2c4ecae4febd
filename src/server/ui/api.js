// Requests to this server's /v1 routes with the tab's API key, and the messages a
// person reads when one is refused.

const KEY = "coax.apiKey";

// The key lives in sessionStorage: entered once, kept while the tab lives, never
// put in a URL (URLs end up in logs).
export function apiKey() {
  return sessionStorage.getItem(KEY) || "";
}

export function setApiKey(key) {
  if (key) sessionStorage.setItem(KEY, key);
  else sessionStorage.removeItem(KEY);
}

export function headers(extra = {}) {
  const h = { Accept: "application/json", ...extra };
  const key = apiKey();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

// A refused request: its status and the problem document's detail.
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem?.detail || problem?.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}

export async function problemOf(response) {
  try {
    return await response.json();
  } catch {
    return null;
  }
}

export async function getJson(path, signal) {
  const response = await fetch(path, { headers: headers(), signal });
  if (!response.ok) throw new ApiError(response.status, await problemOf(response));
  return response.json();
}

// What to tell the user about a refused request.
export function explain(error) {
  if (error instanceof ApiError) {
    if (error.status === 401) {
      return apiKey()
        ? "The server refused this API key (401). Enter a valid key above."
        : "This server needs an API key (401). Enter it above.";
    }
    if (error.status === 429) return `Too many requests (429): ${error.message}`;
    return `${error.status}: ${error.message}`;
  }
  if (error?.name === "AbortError") return "";
  return `The server cannot be reached (${error?.message || error}).`;
}
