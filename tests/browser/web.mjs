// Drives Debian's Chromium (playwright-core, no bundled browser) against `hubwatch fleet serve`
// for tests/web.rs. The Rust test starts the router, the simulated hubs and two servers; this
// script opens pages, checks what they show, and talks to the test over stdin/stdout:
// it prints `STEP <name> [json]` and, where the test must act, waits for a line on stdin.
// Every wait is for an event on the page (generous timeouts, never a fixed sleep).
// Modes (HW_MODE): `e2e` (the control-room scenario) and `perf` (100 hubs, 5 pages).
import { chromium } from "playwright-core";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import readline from "node:readline";

const A = process.env.HW_URL_A, B = process.env.HW_URL_B || A;
const OUT = process.env.HW_OUT, MODE = process.env.HW_MODE || "e2e";
const LONG = 120000;
const pending = [];
const queued = [];
readline.createInterface({ input: process.stdin }).on("line", (l) => {
  const w = pending.shift();
  if (w) w(l.trim()); else queued.push(l.trim());
});
const nextLine = () => new Promise((res) => (queued.length ? res(queued.shift()) : pending.push(res)));
const step = (name, data) => console.log(`STEP ${name}` + (data === undefined ? "" : " " + JSON.stringify(data)));
async function expectLine(want) {
  const l = await nextLine();
  if (l !== want) throw new Error(`expected "${want}" from the test, got "${l}"`);
}

const profile = mkdtempSync(join(tmpdir(), "hubwatch-chromium-"));
const external = [];
let ctx;
function isLocal(u) {
  const s = u.startsWith("blob:") ? u.slice(5) : u;
  if (s.startsWith("data:") || s === "about:blank") return true;
  try { return new URL(s).hostname === "127.0.0.1"; } catch { return false; }
}
async function wait(page, what, fn, arg) {
  try { await page.waitForFunction(fn, arg, { timeout: LONG, polling: 100 }); }
  catch (e) { throw new Error(`waiting for ${what}: ${e.message.split("\n")[0]}`); }
}
const tile = (id) => `.tile[data-id="${id}"]`;

async function e2e() {
  const a = await ctx.newPage(), b = await ctx.newPage();
  await a.goto(A + "#/farm"); await b.goto(B + "#/farm");
  for (const [p, n] of [[a, "A"], [b, "B"]])
    await wait(p, `19 alive tiles on page ${n}`, () => document.querySelectorAll(".tile[data-state=alive]").length === 19);
  const red0 = await a.locator(".tile[data-worst=red]").count();
  if (red0 !== 0) throw new Error(`${red0} red tiles before any loosening`);
  step("base-ready");
  await expectLine("go");
  await wait(a, "20 tiles", () => document.querySelectorAll(".tile").length === 20);
  const id = "west/syn-000";
  await wait(a, `${id} green before the loosening`, (s) => document.querySelector(s)?.dataset.worst === "green", tile(id));
  step("west-green");
  await wait(a, `${id} red`, (s) => document.querySelector(s)?.dataset.worst === "red", tile(id));
  const redTiles = await a.locator(".tile[data-worst=red]").evaluateAll((t) => t.map((e) => e.dataset.id));
  step("west-red", { red: redTiles });
  await a.screenshot({ path: join(OUT, "farm.png") });

  // The alarms view, reached with the keyboard on both pages.
  await a.keyboard.press("2"); await b.keyboard.press("2");
  const row = `#alarms tr[data-hub="${id}"][data-open="1"]`;
  const isRed = (sel) => [...document.querySelectorAll(sel)].some((r) => r.textContent.includes("bolt 4 yellow → red"));
  for (const [p, n] of [[a, "A"], [b, "B"]])
    await wait(p, `the bolt 4 red alarm in the alarms view of page ${n}`, isRed, row);
  const redRow = (p) => p.locator(row).filter({ hasText: "bolt 4 yellow → red" });
  if ((await redRow(b).getAttribute("data-acked")) !== "0") throw new Error("the alarm was acknowledged before anyone did");
  await redRow(a).locator("button.ack").click();
  const acked = (sel) => [...document.querySelectorAll(sel)].some((r) => r.textContent.includes("bolt 4 yellow → red") && r.dataset.acked === "1");
  await wait(b, "the acknowledgement on page B (another server)", acked, row);
  await wait(a, "the acknowledgement on page A", acked, row);
  const ackText = await redRow(b).locator(".acked").textContent();
  step("acked", { page_b: ackText });
  await a.screenshot({ path: join(OUT, "alarms.png") });

  // The hub view, opened from its tile with the keyboard; then a raw download.
  await a.keyboard.press("1");
  await a.focus(tile(id));
  await a.keyboard.press("Enter");
  await wait(a, "the hub view with six bolts and bolt 4 red", () =>
    document.body.dataset.view === "hub" && document.querySelectorAll("#bolts tbody tr").length === 6 &&
    document.querySelector('#bolts tr[data-bolt="4"] .light')?.dataset.light === "red");
  await wait(a, "three seconds of tip history", () => (window.hubwatch.hub?.tip_history.length || 0) >= 3);
  await wait(a, "process health rows", () => document.querySelectorAll("#procs tbody tr").length >= 1);
  await a.screenshot({ path: join(OUT, "hub.png") });
  await a.fill("#raw-seconds", "3");
  const [dl] = await Promise.all([a.waitForEvent("download", { timeout: LONG }), a.click("#raw-download")]);
  const file = join(OUT, "raw.mcap");
  await dl.saveAs(file);
  await wait(a, "the download's status line", () => document.querySelector("#raw-status").textContent.startsWith("saved"));
  step("downloaded", { file, name: dl.suggestedFilename() });

  // Kill the west hub: its tile turns gone, the others stay alive.
  await a.keyboard.press("1");
  step("kill");
  await expectLine("killed");
  await wait(a, `${id} gone`, (s) => document.querySelector(s)?.dataset.state === "gone", tile(id));
  const alive = await a.locator(".tile[data-state=alive]").count();
  step("gone", { alive, title: await a.title() });
}

async function perf() {
  const n = Number(process.env.HW_PAGES || 5), hubs = Number(process.env.HW_HUBS || 100);
  const pages = [];
  for (let i = 0; i < n; i++) { const p = await ctx.newPage(); await p.goto(A + "#/farm"); pages.push(p); }
  for (const p of pages) await wait(p, `${hubs} alive tiles`, (k) => document.querySelectorAll(".tile[data-state=alive]").length === k, hubs);
  const reset = (ps) => Promise.all(ps.map((p) => p.evaluate(() => { window.hubwatch.renders.length = 0; window.hubwatch.scripts.length = 0; })));
  const stats = async (ps, key) => {
    const all = [];
    for (const p of ps) all.push(...(await p.evaluate((k) => window.hubwatch[k].slice(), key)));
    all.sort((x, y) => x - y);
    const q = (f) => all.length ? all[Math.min(all.length - 1, Math.floor(f * all.length))] : null;
    return { count: all.length, p50_ms: q(0.5), p95_ms: q(0.95), max_ms: all[all.length - 1] ?? null };
  };
  await reset(pages);
  step("pages-ready");
  await expectLine("done");
  const five = { total: await stats(pages, "renders"), script: await stats(pages, "scripts") };
  // One page alone as well: the five share the machine's cores.
  for (const p of pages.slice(1)) await p.close();
  await reset(pages.slice(0, 1));
  step("solo-ready");
  await expectLine("done");
  const one = { total: await stats(pages.slice(0, 1), "renders"), script: await stats(pages.slice(0, 1), "scripts") };
  step("renders", { five, one });
}

let code = 0;
try {
  ctx = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.HW_CHROMIUM || "/usr/bin/chromium",
    headless: true,
    acceptDownloads: true,
    viewport: { width: 1600, height: 1000 },
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  ctx.on("request", (r) => { if (!isLocal(r.url())) external.push(r.url()); });
  if (MODE === "perf") await perf(); else await e2e();
  step("external", { requests: external });
} catch (e) {
  console.log("FAIL " + e.message);
  code = 1;
} finally {
  if (ctx) await ctx.close().catch(() => {});
  rmSync(profile, { recursive: true, force: true });
}
process.exit(code);
