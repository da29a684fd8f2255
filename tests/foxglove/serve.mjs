// Static server for the host page, the bundle and one MCAP log, with HTTP range requests
// (Foxglove's remote-file source reads an indexed MCAP by byte ranges). Loopback only.
import fs from "node:fs";
import http from "node:http";
import path from "node:path";
import { fileURLToPath } from "node:url";

const HERE = path.dirname(fileURLToPath(import.meta.url));

const TYPES = {
  ".html": "text/html; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".mjs": "text/javascript; charset=utf-8",
  ".json": "application/json; charset=utf-8",
  ".wasm": "application/wasm",
  ".png": "image/png",
  ".svg": "image/svg+xml",
  ".ttf": "font/ttf",
  ".woff": "font/woff",
  ".woff2": "font/woff2",
  ".mcap": "application/octet-stream",
};

// Only these parts of node_modules are served.
const SERVED_MODULES = ["react/umd/", "react-dom/umd/", "@foxglove/studio-base/assets/"];

/**
 * Parses a single `bytes=` range against a file of `size` bytes.
 * Returns {start, end} (inclusive), "unsatisfiable", or undefined when there is no usable range.
 */
export function parseRange(header, size) {
  if (header == undefined) return undefined;
  const m = /^bytes=(\d*)-(\d*)$/.exec(header.trim());
  if (!m || (m[1] === "" && m[2] === "")) return undefined; // multi-range or garbage: whole file
  let start;
  let end;
  if (m[1] === "") {
    const suffix = Number(m[2]);
    if (suffix === 0) return "unsatisfiable";
    start = Math.max(0, size - suffix);
    end = size - 1;
  } else {
    start = Number(m[1]);
    end = m[2] === "" ? size - 1 : Math.min(Number(m[2]), size - 1);
  }
  if (start >= size || start > end) return "unsatisfiable";
  return { start, end };
}

/**
 * Starts the server on 127.0.0.1 (port 0 = a free one). `routes` maps URL paths to files
 * (e.g. {"/run.mcap": "/abs/run.mcap", "/layout.json": "/abs/layout.json"}).
 * Resolves to {server, port, url, stats}.
 */
export function startServer({ routes, port = 0, log = () => {} }) {
  const stats = { requests: 0, rangeRequests: 0, bytesServed: 0, notFound: [] };
  const fixed = new Map(Object.entries({ "/": path.join(HERE, "host.html"), "/host.html": path.join(HERE, "host.html"), "/host.js": path.join(HERE, "host.js"), ...routes }));

  function resolve(urlPath) {
    if (fixed.has(urlPath)) return fixed.get(urlPath);
    if (urlPath.startsWith("/node_modules/")) {
      const rel = urlPath.slice("/node_modules/".length);
      if (rel.includes("..") || !SERVED_MODULES.some((p) => rel.startsWith(p))) return undefined;
      return path.join(HERE, "node_modules", rel);
    }
    return undefined;
  }

  const server = http.createServer((req, res) => {
    stats.requests++;
    let urlPath;
    try {
      urlPath = decodeURIComponent(new URL(req.url, "http://127.0.0.1").pathname);
    } catch {
      res.writeHead(400).end();
      return;
    }
    const file = resolve(urlPath);
    let st;
    try {
      st = file && fs.statSync(file);
    } catch {
      st = undefined;
    }
    if (!st || !st.isFile()) {
      stats.notFound.push(urlPath);
      log(`404 ${req.method} ${urlPath}`);
      res.writeHead(404, { "Content-Type": "text/plain" }).end("not found\n");
      return;
    }
    if (req.method !== "GET" && req.method !== "HEAD") {
      res.writeHead(405, { Allow: "GET, HEAD" }).end();
      return;
    }
    const headers = {
      "Content-Type": TYPES[path.extname(file)] ?? "application/octet-stream",
      "Accept-Ranges": "bytes",
      "Last-Modified": st.mtime.toUTCString(),
      ETag: `"${st.size.toString(16)}-${Math.floor(st.mtimeMs).toString(16)}"`,
      "Cache-Control": "no-cache",
      "Access-Control-Allow-Origin": "*",
      "Access-Control-Expose-Headers": "Accept-Ranges, Content-Length, Content-Range, ETag",
    };
    const range = parseRange(req.headers.range, st.size);
    if (range === "unsatisfiable") {
      res.writeHead(416, { ...headers, "Content-Range": `bytes */${st.size}` }).end();
      return;
    }
    let start = 0;
    let end = st.size - 1;
    let status = 200;
    if (range) {
      stats.rangeRequests++;
      ({ start, end } = range);
      status = 206;
      headers["Content-Range"] = `bytes ${start}-${end}/${st.size}`;
    }
    headers["Content-Length"] = String(end - start + 1);
    res.writeHead(status, headers);
    if (req.method === "HEAD" || st.size === 0) {
      res.end();
      return;
    }
    stats.bytesServed += end - start + 1;
    const stream = fs.createReadStream(file, { start, end });
    stream.on("error", () => res.destroy());
    stream.pipe(res);
  });

  return new Promise((resolveP, reject) => {
    server.once("error", reject);
    server.listen(port, "127.0.0.1", () => {
      const p = server.address().port;
      resolveP({ server, port: p, url: `http://127.0.0.1:${p}`, stats });
    });
  });
}

// `node serve.mjs --mcap RUN.mcap --layout LAYOUT.json [--port N]`: serve for a person's browser.
if (process.argv[1] && fileURLToPath(import.meta.url) === path.resolve(process.argv[1])) {
  const args = process.argv.slice(2);
  const get = (k) => {
    const i = args.indexOf(k);
    return i >= 0 ? args[i + 1] : undefined;
  };
  const mcap = get("--mcap");
  const layout = get("--layout");
  if (!mcap || !layout) {
    console.error("usage: node serve.mjs --mcap RUN.mcap --layout LAYOUT.json [--port N]");
    process.exit(2);
  }
  const { url } = await startServer({
    routes: { "/run.mcap": path.resolve(mcap), "/layout.json": path.resolve(layout) },
    port: Number(get("--port") ?? 0),
    log: (l) => console.error(l),
  });
  console.log(`${url}/?ds=remote-file&ds.url=${encodeURIComponent(url + "/run.mcap")}`);
}
