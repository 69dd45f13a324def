// Opens the station's viewer in headless Chromium, waits for it to draw, saves a screenshot and
// prints one JSON line: the counts of pixels of the colours the station draws with (the vehicle's
// blue, the objects' orange, the faces' coverage colours from red to green) and every request to a host off the
// loopback. Usage: node view_check.mjs URL SCREENSHOT.png WAIT_MS
import { chromium } from "playwright-core";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const [url, screenshot, waitMs] = process.argv.slice(2);
const profile = mkdtempSync(join(tmpdir(), "sar-chromium-"));
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: "/usr/bin/chromium",
  headless: true,
  viewport: { width: 1280, height: 800 },
  args: [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
  ],
});
// Every request the page tried towards a host off the loopback, and what became of it: the
// browser's refusal (the content policy) or anything else (it left the machine, or tried to).
const offLoopback = new Map();
const offHost = (url) => {
  const u = new URL(url);
  return !["127.0.0.1", "localhost", "[::1]"].includes(u.hostname) && !["data:", "blob:", "about:"].includes(u.protocol);
};
const page = browser.pages()[0] ?? (await browser.newPage());
page.on("console", (m) => {
  if (/Content Security Policy/i.test(m.text())) {
    const url = (m.text().match(/'(https?:[^']+)'/) || [])[1];
    if (url && offHost(url)) offLoopback.set(url, "refused by the content policy");
  }
});
page.on("request", (r) => offHost(r.url()) && !offLoopback.has(r.url()) && offLoopback.set(r.url(), "sent"));
page.on("requestfailed", (r) => offHost(r.url()) && offLoopback.set(r.url(), "failed: " + (r.failure()?.errorText ?? "")));
page.on("response", (r) => offHost(r.url()) && offLoopback.set(r.url(), "answered"));
await page.goto(url, { waitUntil: "load", timeout: 60000 });
await page.waitForTimeout(Number(waitMs));
const png = await page.screenshot({ path: screenshot });
// Count the colours in the screenshot itself (what a person would see), decoded in the page.
const counts = await page.evaluate(async (b64) => {
  const img = new Image();
  img.src = "data:image/png;base64," + b64;
  await img.decode();
  const c = document.createElement("canvas");
  [c.width, c.height] = [img.width, img.height];
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  // Only the 3D view (the station's layout: the left three quarters below the top bar).
  const n = { vehicle_blue: 0, object_orange: 0, coverage: 0, coverage_red: 0, coverage_green: 0, pixels: 0 };
  for (let i = 0; i < d.length; i += 4) {
    const [x, y] = [(i / 4) % c.width, Math.floor(i / 4 / c.width)];
    if (x > 0.7 * c.width || y < 0.08 * c.height || y > 0.92 * c.height) continue;
    n.pixels++;
    const [r, gg, b] = [d[i], d[i + 1], d[i + 2]];
    if (r < 90 && gg > 100 && gg < 190 && b > 200) n.vehicle_blue++;
    if (r > 200 && gg > 110 && gg < 200 && b < 70) n.object_orange++;
    // The faces' colours run from red (none searched) over olive to green (all): (230 (1 - f), 60 + 160 f, 40).
    const orange = r > 200 && gg > 110 && gg < 200 && b < 70;
    if (!orange && b < 90 && r + gg > 150 && Math.abs(r + gg * 230 / 160 - 316) < 90) n.coverage++;
    if (r > 170 && gg < 110 && b < 80) n.coverage_red++;
    if (gg > 150 && r < 140 && b < 110) n.coverage_green++;
  }
  return n;
}, png.toString("base64"));
const requests = [...offLoopback].map(([url, outcome]) => ({ url, outcome }));
console.log(JSON.stringify({ ...counts, off_loopback_requests: requests }));
await browser.close();
