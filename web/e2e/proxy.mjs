// adviser browser test behind Debian's nginx with TLS, under a path, with
// the shipped configuration (deploy/nginx/adviser.conf: only its address,
// port, name and certificate paths replaced): the whole study flow from
// consent to completion code through https://127.0.0.1:PORT/burger/, a
// room of two pages (their socket upgraded through nginx), and the session
// limit keyed by each client's forwarded address. Reports consent -> first
// frame through the proxy beside direct.

import fs from "node:fs";
import https from "node:https";
import net from "node:net";
import path from "node:path";
import { execFileSync, spawn } from "node:child_process";
import { playToQuestionnaire } from "./serve.mjs";

const NGINX = "/usr/sbin/nginx";

function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer();
    s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => resolve(p)); });
  });
}

function serve(root, site, dir, children, studyLines) {
  const studyFile = path.join(dir, "study.toml");
  fs.writeFileSync(studyFile, studyLines.join("\n") + "\n");
  const srv = spawn(path.join(root, "target/release/adviser"), ["serve", "--study", studyFile, "--data", path.join(dir, "data"),
    "--bind", "127.0.0.1:0", "--web", site, "--scenarios", path.join(root, "assets/scenarios"), "--base-path", "/burger",
    "--trusted-proxy", "127.0.0.1"], { stdio: ["ignore", "pipe", "inherit"] });
  children.push(srv);
  return new Promise((resolve, reject) => {
    let buf = "";
    srv.stdout.on("data", (d) => {
      buf += d;
      const m = buf.match(/researcher page: http:\/\/127\.0\.0\.1:(\d+)\/burger\/researcher/);
      if (m) resolve({ srv, port: Number(m[1]), token: fs.readFileSync(path.join(dir, "data/researcher-token"), "utf8").trim() });
    });
    srv.on("exit", (code) => reject(new Error(`adviser serve exited with ${code}`)));
  });
}

/** The shipped nginx configuration for `upstream` on `port`, with the test's certificate in `certs`, its files in `dir`. */
function nginxConf(root, dir, certs, port, upstream) {
  let conf = fs.readFileSync(path.join(root, "deploy/nginx/adviser.conf"), "utf8");
  for (const [from, to] of [
    ["listen 443 ssl;", `listen 127.0.0.1:${port} ssl;`],
    ["server_name lab.example.org;", "server_name 127.0.0.1;"],
    ["/etc/ssl/certs/lab.example.org.pem", path.join(certs, "cert.pem")],
    ["/etc/ssl/private/lab.example.org.key", path.join(certs, "key.pem")],
    ["server 127.0.0.1:8080;", `server 127.0.0.1:${upstream};`],
  ]) {
    if (!conf.includes(from)) throw new Error(`deploy/nginx/adviser.conf no longer has \`${from}\``);
    conf = conf.replace(from, to);
  }
  // The test's own frame around it: a plain process, everything in `dir`.
  return `user root;\nworker_processes 1;\ndaemon off;\npid ${dir}/nginx.pid;\nerror_log ${dir}/error.log warn;\n`
    + `events { worker_connections 256; }\nhttp {\n  access_log off;\n  client_body_temp_path ${dir}/body;\n`
    + `  proxy_temp_path ${dir}/proxy;\n  fastcgi_temp_path ${dir}/fastcgi;\n  uwsgi_temp_path ${dir}/uwsgi;\n`
    + `  scgi_temp_path ${dir}/scgi;\n  types { text/html html; }\n${conf}\n}\n`;
}

/** A JSON request through the proxy (self-signed: not verified), with extra headers. */
function request(url, method, body, headers = {}) {
  return new Promise((resolve, reject) => {
    const data = body === undefined ? null : JSON.stringify(body);
    const req = https.request(url, { method, rejectUnauthorized: false,
      headers: { ...(data ? { "Content-Type": "application/json" } : {}), ...headers } }, (res) => {
      let text = "";
      res.on("data", (d) => { text += d; });
      res.on("end", () => resolve({ status: res.statusCode, text }));
    });
    req.on("error", reject);
    if (data) req.write(data);
    req.end();
  });
}

export async function proxyFlow(args) {
  // Every process started here stops again, also when a step fails.
  const children = [];
  try {
    await proxySteps(args, children);
  } finally {
    for (const c of children) c.kill("SIGTERM");
  }
}

async function proxySteps({ browser, root, site, check, shot }, children) {
  console.log("--- behind nginx with TLS under /burger/ (deploy/nginx/adviser.conf)");
  if (!fs.existsSync(NGINX)) {
    check(false, `behind a proxy: ${NGINX} is missing (.ci/run installs Debian's nginx)`);
    return;
  }
  const dir = fs.mkdtempSync(path.join(root, "target/e2e/proxy-"));
  execFileSync("openssl", ["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", path.join(dir, "key.pem"),
    "-out", path.join(dir, "cert.pem"), "-days", "1", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
  { stdio: "ignore" });
  const one = fs.mkdtempSync(path.join(dir, "one-"));
  const a = await serve(root, site, one, children, [
    'id = "e2e-proxy"', 'title = "Behind a proxy (e2e)"', 'scenario = "burger-study"', 'conditions = ["least-limiting"]',
    "duration_s = 10", 'consent = "You agree to take part in a test."', "sessions_per_minute = 3",
  ]);
  // nginx in front of the server on `upstream`, on a port of its own, up once the study answers through it.
  const nginxes = [];
  async function startNginx(upstream, studyId) {
    const port = await freePort();
    const sub = fs.mkdtempSync(path.join(dir, "nginx-"));
    const conf = path.join(sub, "nginx.conf");
    fs.writeFileSync(conf, nginxConf(root, sub, dir, port, upstream));
    const n = spawn(NGINX, ["-c", conf, "-p", sub], { stdio: ["ignore", "inherit", "inherit"] });
    nginxes.push(n);
    children.push(n);
    const url = `https://127.0.0.1:${port}/burger`;
    for (let i = 0; i < 200; i++) {
      const r = await request(`${url}/api/study`, "GET").catch(() => null);
      if (r && r.status === 200 && r.text.includes(`"${studyId}"`)) return { port, base: url };
      await new Promise((res) => setTimeout(res, 100));
    }
    throw new Error(`nginx on ${port} does not pass ${studyId} on`);
  }
  const { port, base } = await startNginx(a.port, "e2e-proxy");
  // The browser takes the test's self-signed certificate (run.mjs launches it with ignoreHTTPSErrors).
  const ctx = browser;
  const errors = [];
  // Consent -> the game's first frame (its start screen), through the proxy or directly.
  async function consentToFrame(url, pid) {
    const page = await ctx.newPage();
    page.on("console", (m) => { if (m.type() === "error") errors.push(`${pid}: ${m.text()}`); });
    page.on("pageerror", (e) => errors.push(`${pid}: ${e}`));
    await page.goto(`${url}/?PROLIFIC_PID=${pid}`);
    await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    await page.check("#consent");
    const t0 = Date.now();
    await page.click("#consent-form button[type=submit]");
    await page.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 20 });
    return { page, ms: Date.now() - t0 };
  }
  const direct = await consentToFrame(`http://127.0.0.1:${a.port}/burger`, "direct-1");
  await direct.page.close();
  const { page, ms } = await consentToFrame(base, "proxy-1");
  console.log(`     consent -> first frame: ${ms} ms through nginx with TLS, ${direct.ms} ms direct (${(ms / Math.max(1, direct.ms)).toFixed(2)}x)`);
  await playToQuestionnaire(page);
  const items = await page.$$eval("fieldset.scale input[type=radio][value='4']", (els) => els.map((e) => e.name));
  for (const name of items) await page.check(`input[name="${name}"][value="4"]`);
  await page.check('input[name="attention_check"][value="1"]');
  await page.fill('input[name="Age"]', "30");
  await page.check('input[name="Gender"][value="Female"]');
  await page.check('input[name="Fluency"][value="Native"]');
  await page.check('input[name="VideoGameHabit"][value="Never"]');
  await page.click("#questionnaire button[type=submit]");
  await page.waitForSelector("#page-done:not([hidden])", { timeout: 15000 });
  const code = (await page.textContent("#completion-code")).trim();
  check(/^[0-9A-F]{10}$/.test(code), `behind nginx: the whole flow through ${base}/ ends at a completion code (${code})`);
  await shot(page, "proxy-done");
  await page.close();
  const csv = (await request(`${base}/api/export/sessions.csv`, "GET", undefined, { Authorization: `Bearer ${a.token}` })).text;
  check(csv.includes("proxy-1") && csv.split("\n").some((l) => l.startsWith("proxy-1,") && l.includes(",finished,")),
    "behind nginx: the session is stored as finished");
  // The session limit counts each forwarded client on its own (3 a minute each here).
  const create = (pid, xff) => request(`${base}/api/sessions`, "POST", { participant_id: pid }, { "X-Forwarded-For": xff });
  const first = [];
  for (let i = 0; i < 4; i++) first.push((await create(`limit-a-${i}`, "203.0.113.7")).status);
  const other = (await create("limit-b-0", "203.0.113.8")).status;
  check(first.join(",") === "201,201,201,429" && other === 201,
    `behind nginx: the session limit sees each client's forwarded address (203.0.113.7: ${first}; 203.0.113.8: ${other})`);
  a.srv.kill("SIGTERM");

  // A room of two pages through the proxy: nginx upgrades the socket.
  const two = fs.mkdtempSync(path.join(dir, "two-"));
  const b = await serve(root, site, two, children, [
    'id = "e2e-proxy-rooms"', 'title = "Two behind a proxy (e2e)"', 'scenario = "burger-duo"', 'conditions = ["least-limiting"]',
    "duration_s = 10", "humans = 2", "lobby_timeout_s = 30", "round_deadline_ms = 600", "start_timeout_s = 15",
    'consent = "You agree to take part in a test."',
  ]);
  const second = await startNginx(b.port, "e2e-proxy-rooms");
  const roomBase = second.base;
  const seat = async (pid) => {
    const p = await ctx.newPage();
    p.on("console", (m) => { if (m.type() === "error") errors.push(`${pid}: ${m.text()}`); });
    const sockets = [];
    p.on("websocket", (ws) => sockets.push(ws.url()));
    await p.goto(`${roomBase}/?PROLIFIC_PID=${pid}`);
    await p.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    await p.check("#consent");
    await p.click("#consent-form button[type=submit]");
    return { p, sockets };
  };
  const [x, y] = [await seat("proxy-room-a"), await seat("proxy-room-b")];
  for (const { p } of [x, y]) {
    await p.waitForFunction(() => window.adviser && ["start", "playing"].includes(window.adviser.screen()), null, { timeout: 20000 });
    if ((await p.evaluate(() => window.adviser.screen())) === "start") {
      await p.click("#glcanvas", { position: { x: 683, y: 300 } });
      await p.keyboard.press("Enter");
    }
  }
  check(x.sockets.concat(y.sockets).every((u) => u.startsWith(`wss://127.0.0.1:${second.port}/burger/api/room/socket`)) && x.sockets.length > 0,
    `behind nginx: the room's sockets go through the proxy (${x.sockets[0]})`);
  for (let i = 0; i < 30; i++) {
    for (const { p } of [x, y]) if ((await p.evaluate(() => window.adviser.screen())) === "playing") await p.keyboard.press("Space");
    await new Promise((r) => setTimeout(r, 400));
  }
  await Promise.all([x, y].map(({ p }) => p.waitForSelector("#page-questionnaire:not([hidden])", { timeout: 30000 })));
  const rooms = (await request(`${roomBase}/api/export/rooms.csv`, "GET", undefined, { Authorization: `Bearer ${b.token}` })).text;
  check(rooms.split("\n").length >= 2 && rooms.includes("finished") && rooms.includes("proxy-room-a"),
    "behind nginx: two pages play one room to its end");
  check(errors.length === 0, `behind nginx: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await x.p.close();
  await y.p.close();
  b.srv.kill("SIGTERM");
  for (const n of nginxes) n.kill("SIGTERM");
  fs.rmSync(dir, { recursive: true, force: true });
}
