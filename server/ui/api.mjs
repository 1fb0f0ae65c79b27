// The daemon's HTTP API as the page uses it: JSON requests with the bearer token, errors as
// ApiError with the daemon's status, code and message.
//
// The token is kept in sessionStorage: it lasts as long as the tab, is not sent anywhere by
// the browser on its own (unlike a cookie), and is not written to disk for other tabs or
// later visits (unlike localStorage).

const kTokenKey = "sindyrld.token";

export class ApiError extends Error {
  constructor(status, code, message) {
    super(message);
    this.status = status;
    this.code = code;
  }
}

export const tokens = {
  get() {
    try {
      return sessionStorage.getItem(kTokenKey) || "";
    } catch (e) {
      return "";
    }
  },
  set(token) {
    sessionStorage.setItem(kTokenKey, token);
  },
  clear() {
    sessionStorage.removeItem(kTokenKey);
  },
};

export function authHeaders() {
  const token = tokens.get();
  return token ? { Authorization: `Bearer ${token}` } : {};
}

export async function request(method, path, body) {
  const headers = { Accept: "application/json", ...authHeaders() };
  const init = { method, headers, cache: "no-store" };
  if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (e) {
    throw new ApiError(0, "unreachable", `the daemon did not answer ${method} ${path}`);
  }
  if (response.status === 204) return null;
  let json = null;
  try {
    json = await response.json();
  } catch (e) {
    json = null;
  }
  if (!response.ok) {
    const error = json && json.error ? json.error : {};
    throw new ApiError(
      response.status,
      error.code || "http_" + response.status,
      error.message || `${method} ${path} answered ${response.status}`,
    );
  }
  return json;
}

export const get = (path) => request("GET", path);

export function sessionPath(id, rest = "") {
  return `/v1/sessions/${encodeURIComponent(id)}${rest}`;
}
