// The viewer in a real browser: Debian's Chromium, headless, driven by puppeteer-core. Starts the
// real cast-server (with a token: the page's files load without it, its API calls send it), makes
// a scene and a quick plan through the API, opens /viewer/?plan=..., sets t = T/2 and checks that
// every drawn link's matrix is the server's forward kinematics at T/2 (GET .../poses, 1e-6), that
// every plot series has its number of points, and that the closest pair is labelled; then writes
// a screenshot for a person to look at. The plan carries a post: it is drawn where its link is.
// Usage: node test_viewer.cjs CAST_SERVER SOURCE_DIR SCREENSHOT.png
// Exit 77 (skipped) when Chromium or puppeteer-core is missing, saying which.
"use strict";

const { spawn } = require("node:child_process");
const fs = require("node:fs");
const os = require("node:os");
const path = require("node:path");

const CHROMIUM = process.env.CAST_CHROMIUM || "/usr/bin/chromium";
const TOKEN = "viewer-test-token";
const [serverBinary, sourceDir, screenshotPath] = process.argv.slice(2);

function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(77);
}

if (!fs.existsSync(CHROMIUM)) {
  skip(`${CHROMIUM} is missing: scripts/setup installs Debian's chromium`);
}
let puppeteer;
try {
  puppeteer = require("puppeteer-core");
} catch (error) {
  skip(`puppeteer-core is not installed (${error.message.split("\n")[0]}): the build fetches ` +
       "it with npm ci into build/tests/viewer/npm (scripts/setup installs npm)");
}

let failures = 0;
function check(condition, message) {
  if (condition) {
    console.log(`ok: ${message}`);
  } else {
    failures += 1;
    console.log(`FAIL: ${message}`);
  }
}

function startServer(dataDir) {
  const child = spawn(serverBinary, ["--host", "127.0.0.1", "--port", "0", "--data-dir", dataDir,
                                     "--token", TOKEN], { stdio: ["ignore", "pipe", "inherit"] });
  return new Promise((resolve, reject) => {
    let buffer = "";
    child.stdout.on("data", (chunk) => {
      buffer += chunk;
      const match = buffer.match(/cast-server: listening on (http:\/\/\S+)/);
      if (match) resolve({ child, url: match[1] });
    });
    child.on("exit", (code) => reject(new Error(`cast-server exited with ${code}`)));
  });
}

async function api(url, method, route, body) {
  const response = await fetch(url + route, {
    method,
    headers: { Authorization: `Bearer ${TOKEN}`, "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  if (!response.ok) throw new Error(`${method} ${route}: ${response.status} ${text.slice(0, 300)}`);
  return JSON.parse(text);
}

// A short turn of robot1's first axis (tests/server's quick plan), carrying `attached`.
function planRequest(sceneId, attached = []) {
  const example = JSON.parse(fs.readFileSync(
    path.join(sourceDir, "examples/post_and_lintel/plan.json"), "utf8"));
  const start = example.start.joint_values;
  const robot1 = start.slice(0, 9);
  robot1[3] += 0.4;
  return {
    scene: sceneId, start: { joint_values: start },
    goal: { robot1: { configuration: { joint_values: robot1 } } },
    attached, options: { seed: 1, time_limit_s: 30 },
  };
}

function box(id, [x, y, z], size) {
  return { id, mesh: { dtype: "compas.geometry/Box", data: {
    frame: { point: [x, y, z], xaxis: [1, 0, 0], yaxis: [0, 1, 0] },
    xsize: size, ysize: size, zsize: size } } };
}

function multiply(a, b) {
  return a.map((row) => [0, 1, 2, 3].map((c) => row.reduce((sum, v, k) => sum + v * b[k][c], 0)));
}

function largestDifference(a, b) {
  let worst = 0;
  for (let r = 0; r < 4; ++r) {
    for (let c = 0; c < 4; ++c) worst = Math.max(worst, Math.abs(a[r][c] - b[r][c]));
  }
  return worst;
}

async function main() {
  const dataDir = fs.mkdtempSync(path.join(os.tmpdir(), "cast-viewer-test-"));
  const { child, url } = await startServer(path.join(dataDir, "data"));
  let browser = null;
  try {
    // Where robot1's tool flange starts (from a first plan), then a scene with a crate and a
    // small post just below the flange, which the plan shown carries.
    const crate = box("crate", [6.5, 5.5, 0.3], 0.4);
    const first = await api(url, "POST", "/v1/scenes", { robot: "bar_lab", objects: [crate] });
    const probe = await api(url, "POST", "/v1/plans", planRequest(first.id));
    const flange = (await api(url, "GET", `/v1/plans/${probe.id}/poses?t=0&links=robot1_tool0`))
      .poses[0].links.robot1_tool0.matrix;
    const post = box("post", [flange[0][3], flange[1][3], flange[2][3] - 0.15], 0.06);
    const scene = await api(url, "POST", "/v1/scenes", { robot: "bar_lab", objects: [crate, post] });
    const plan = await api(url, "POST", "/v1/plans", planRequest(
      scene.id, [{ object: "post", link: "robot1_tool0" }]));
    check(plan.status === "succeeded", `plan ${plan.id} (carrying the post) succeeded`);
    const samples = plan.trajectory.data.points.length;

    browser = await puppeteer.launch({
      executablePath: CHROMIUM,
      headless: true,
      args: ["--no-sandbox", "--headless=new", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--window-size=1600,1000"],
      defaultViewport: { width: 1600, height: 1000 },
    });
    const page = await browser.newPage();
    const consoleErrors = [];
    page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
    page.on("pageerror", (e) => consoleErrors.push(String(e)));
    await page.goto(`${url}/viewer/?plan=${plan.id}&token=${TOKEN}&field=1&z=0.3`,
                    { waitUntil: "load" });
    const ready = await page.evaluate(() => window.castViewer.ready);
    const error = await page.evaluate(() => window.castViewer.error);
    check(ready === true, `the page loaded the plan${error ? ": " + error : ""}`);
    check(!(await page.url()).includes("token="), "the token is not left in the address bar");

    const duration = await page.evaluate(() => window.castViewer.duration);
    check(Math.abs(duration - plan.duration_s) < 1e-9, `duration ${duration} s`);
    const half = duration / 2;
    await page.evaluate((t) => window.castViewer.setTime(t), half);
    const drawn = await page.evaluate(() => window.castViewer.linkMatrices());
    const server = await api(url, "GET", `/v1/plans/${plan.id}/poses?t=${half}`);
    const names = Object.keys(drawn);
    check(names.length > 10, `${names.length} link meshes drawn`);
    let worst = 0;
    for (const name of names) {
      worst = Math.max(worst, largestDifference(drawn[name], server.poses[0].links[name].matrix));
    }
    check(worst <= 1e-6, `links posed at t = T/2 as the server's FK (largest difference ${worst})`);
    const carried = await page.evaluate(() => window.castViewer.carriedMatrices());
    const planScene = await api(url, "GET", `/v1/plans/${plan.id}/scene`);
    check(planScene.carried.length === 1 && carried.post !== undefined &&
          largestDifference(carried.post, multiply(server.poses[0].links.robot1_tool0.matrix,
                                                   planScene.carried[0].X_LO)) <= 1e-6,
          "the carried post is drawn at its link's pose at T/2 times X_LO");
    // The housings at T/2: a tube per branch of each learned hose, a sphere set per tool loop.
    const q = server.poses[0].joint_values.join(",");
    const cables = (await api(url, "GET", `/v1/robots/bar_lab/cable?joint_values=${q}`)).cables;
    const expected = cables.flatMap((c) => (c.branches || []).map(() => `${c.name} tube`)
                                             .concat(c.spheres ? [`${c.name} spheres`] : []));
    const shapes = (await page.evaluate(() => window.castViewer.cableShapes()))
      .map((s) => `${s.name} ${s.tube ? "tube" : "spheres"}`);
    check(shapes.length >= 2 && JSON.stringify(shapes) === JSON.stringify(expected),
          `the cable housings are drawn at T/2 (${shapes.join(", ")})`);
    const objects = await page.evaluate(() => window.castViewer.objectNames());
    check(JSON.stringify(objects) === JSON.stringify(["crate"]),
          `the scene's objects without the carried one are drawn (${objects})`);

    const counts = await page.evaluate(() => window.castViewer.plotPointCounts());
    const clearanceTimes = Math.min(101, samples);
    const joints = Object.values(counts.positions);
    check(joints.length === 18 && joints.every((n) => n === samples),
          `18 joint position curves of ${samples} points each (${joints.join(",")})`);
    const velocities = Object.values(counts.velocities);
    check(velocities.length === 18 && velocities.every((n) => n === samples),
          `18 joint velocity curves of ${samples} points each`);
    const clearance = counts.clearance;
    check(["obstacle", "self", "arm", "cable"].every((k) => clearance[k] === clearanceTimes),
          `clearance curves of ${clearanceTimes} points (${JSON.stringify(clearance)})`);
    const tools = Object.values(counts.tools);
    check(tools.length === 2 && tools.every((n) => n === samples),
          `two tool paths of ${samples} points each (${JSON.stringify(counts.tools)})`);
    const label = await page.evaluate(() => window.castViewer.closestLabel());
    check(/^\d+\.\d{3} m: \S+ – \S+$/.test(label), `closest pair labelled '${label}'`);
    const legend = await page.$eval("#clearance-legend", (e) => e.textContent);
    check(legend.includes("cable") && !legend.includes("not"),
          `the legend names the cable series (${legend})`);
    await page.evaluate(() => window.castViewer.drawField());
    check(consoleErrors.length === 0, `no errors in the page (${consoleErrors.join(" | ")})`);

    fs.mkdirSync(path.dirname(screenshotPath), { recursive: true });
    await page.screenshot({ path: screenshotPath });
    console.log(`screenshot: ${screenshotPath}`);
  } finally {
    if (browser) await browser.close();
    child.kill("SIGTERM");
    fs.rmSync(dataDir, { recursive: true, force: true });
  }
  console.log(failures === 0 ? "viewer: all checks passed" : `viewer: ${failures} check(s) failed`);
  process.exit(failures === 0 ? 0 : 1);
}

main().catch((error) => {
  console.log(`FAIL: ${error.stack || error}`);
  process.exit(1);
});
