// Opens the live view in headless Chromium and reports what the page drew, as JSON on
// stdout. Usage: node view_test.mjs RECORDING_URL SIM_URL SCREENSHOT.png
//
// * RECORDING_URL (`p3d view`): waits until the page holds the scene, a robot and map
//   cells, then takes the screenshot.
// * SIM_URL (`p3d sim --view`): waits for the robot, presses and holds the up arrow for a
//   second and reports the robot's pose before and after, from the page's own state.
import { chromium } from "playwright-core";

const [recUrl, simUrl, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const out = {};
try {
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 } });
  await page.goto(recUrl);
  await page.waitForFunction(() => window.p3d && window.p3d.scene && window.p3d.robots[0]
    && window.p3d.map.cells.size > 100 && window.p3d.drawn > 2, null, { timeout: 20000 });
  out.recording = await page.evaluate(() => ({
    walls: window.p3d.scene.walls.length,
    robots: Object.keys(window.p3d.robots).length,
    map_cells: window.p3d.map.cells.size,
    trail: (window.p3d.trails[0] || []).length,
    drawn: window.p3d.drawn,
  }));
  await page.waitForTimeout(400);
  await page.screenshot({ path: shot });
  const sim = await browser.newPage({ viewport: { width: 1000, height: 700 } });
  await sim.goto(simUrl);
  await sim.waitForFunction(() => window.p3d && window.p3d.robots[0] && window.p3d.connected,
    null, { timeout: 20000 });
  const before = await sim.evaluate(() => window.p3d.robots[0].pose);
  await sim.evaluate(() => window.p3dSend({ type: "motors", robot: 0, on: true }));
  await sim.keyboard.down("ArrowUp");
  await sim.waitForTimeout(1500);
  await sim.keyboard.up("ArrowUp");
  await sim.waitForTimeout(500);
  const after = await sim.evaluate(() => window.p3d.robots[0].pose);
  out.sim = { before, after, sent: await sim.evaluate(() => window.p3d.sent) };
} catch (e) {
  out.error = String(e);
}
await browser.close();
console.log(JSON.stringify(out));
