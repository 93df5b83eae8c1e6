// Headless-Chromium check of a replay page, driven by tests/browser.rs:
//   node check.mjs PAGE.html PROBES.json [SCREENSHOT.png]
// PROBES.json: { "probes": [{ "label", "t", "heat", "focus", "span", "x", "y", "rgb" }], "play": true }
// Prints one JSON report; exits 1 when a check fails.
import { chromium } from "playwright-core";
import { readFileSync } from "node:fs";
import { pathToFileURL } from "node:url";

const [page_path, probes_path, screenshot] = process.argv.slice(2);
const spec = JSON.parse(readFileSync(probes_path, "utf8"));
const executablePath = process.env.WEAVE_CHROMIUM || "/usr/bin/chromium";
const report = { console_errors: [], failures: [], probes: 0, play: null };

const browser = await chromium.launch({ executablePath, headless: true, args: ["--no-sandbox"] });
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  page.on("console", (m) => { if (m.type() === "error") report.console_errors.push(m.text()); });
  page.on("pageerror", (e) => report.console_errors.push(String(e)));
  page.on("requestfailed", (r) => report.console_errors.push(`request failed: ${r.url()}`));
  page.on("request", (r) => {
    if (!r.url().startsWith("file:") && !r.url().startsWith("data:")) report.failures.push(`network request: ${r.url()}`);
  });
  await page.goto(pathToFileURL(page_path).href);
  await page.waitForFunction(() => document.body.dataset.ready, null, { timeout: 20000 });
  const ready = await page.evaluate(() => document.body.dataset.ready);
  if (ready !== "1") {
    report.failures.push(`viewer did not start: ${await page.textContent("#status")}`);
  } else {
    for (const p of spec.probes) {
      const got = await page.evaluate((p) => {
        const w = window.weaveReplay;
        w.setHeat(p.heat || "");
        w.seek(p.t);
        w.focus(p.focus, p.span);
        const c = w.toCanvas("detail", p.x, p.y);
        return { t: w.time(), px: c.x, py: c.y, rgba: w.pixel("detail", c.x, c.y) };
      }, p);
      report.probes += 1;
      const d = Math.max(...p.rgb.map((v, i) => Math.abs(v - got.rgba[i])));
      if (d > (p.tolerance ?? 2) || Math.abs(got.t - p.t) > 1e-6) {
        report.failures.push(`${p.label}: at t = ${p.t} s pixel (${got.px.toFixed(1)}, ${got.py.toFixed(1)}) is ` +
          `rgb(${got.rgba.slice(0, 3)}), expected rgb(${p.rgb})`);
      }
    }
    if (spec.play) {
      const before = await page.evaluate(() => { window.weaveReplay.seek(window.weaveReplay.frameTime(0)); return window.weaveReplay.time(); });
      const text0 = await page.textContent("#time");
      await page.click("#play");
      await page.waitForTimeout(800);
      const after = await page.evaluate(() => ({ t: window.weaveReplay.time(), playing: window.weaveReplay.playing() }));
      const text1 = await page.textContent("#time");
      const label = await page.textContent("#play");
      report.play = { before, after: after.t, text0, text1, label };
      if (!(after.t > before && after.playing && text1 !== text0 && label === "Pause")) {
        report.failures.push(`play did not advance the time: ${JSON.stringify(report.play)}`);
      }
      await page.click("#play");
    }
    if (screenshot) {
      await page.evaluate((s) => { const w = window.weaveReplay; w.setHeat(s.heat || ""); w.seek(s.t); w.focus(s.focus, s.span); },
        spec.screenshot || { t: 0, focus: 300, span: 200 });
      await page.screenshot({ path: screenshot, fullPage: true });
    }
  }
} finally {
  await browser.close();
}
for (const e of report.console_errors) report.failures.push(`console: ${e}`);
console.log(JSON.stringify(report));
process.exit(report.failures.length === 0 ? 0 : 1);
