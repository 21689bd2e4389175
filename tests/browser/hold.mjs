// Opens a page in headless Chromium and keeps it open for N seconds; prints frames drawn.
import { chromium } from "playwright-core";
const [url, secs] = process.argv.slice(2);
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"] });
const page = await browser.newPage({ viewport: { width: 1200, height: 800 } });
await page.goto(url);
await page.waitForTimeout(Number(secs) * 1000);
const r = await page.evaluate(() => ({ drawn: window.p3d.drawn, cells: window.p3d.map.cells.size,
  robots: Object.keys(window.p3d.robots).length }));
console.log(JSON.stringify(r));
await browser.close();
