// The viewers' one way to call the API (viewer.js, paths.js, mesh.js): the key from the page's #api-key field
// as X-API-Key, and a failed answer thrown as an Error whose message is the service's error message (when the
// body is the API's JSON error) and whose .status is the HTTP status.
window.cagingApi = async function api(path, options = {}) {
  const headers = new Headers(options.headers || {});
  const field = document.getElementById("api-key");
  const key = field && field.value.trim();
  if (key) headers.set("X-API-Key", key);
  const response = await fetch(path, { ...options, headers });
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try {
      const body = await response.json();
      if (body && body.error && body.error.message) message = body.error.message;
      else if (body && body.detail) message = JSON.stringify(body.detail);
    } catch (_) {
      /* not JSON */
    }
    const err = new Error(message);
    err.status = response.status;
    throw err;
  }
  return response;
};
