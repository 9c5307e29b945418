// Renders a Rerun web viewer page headless and writes a PNG.
// usage: node shot.mjs URL OUT.png [WIDTH HEIGHT SETTLE_SECONDS]
import { writeFileSync } from "node:fs";
import { chromium } from "playwright-core";

const [url, out, width = "1600", height = "900", settle = "8"] = process.argv.slice(2);
if (!url || !out) {
  console.error("usage: node shot.mjs URL OUT.png [WIDTH HEIGHT SETTLE_SECONDS]");
  process.exit(2);
}
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  // Software WebGL: no GPU on a CI machine or a server.
  args: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--no-sandbox"],
});
try {
  const page = await browser.newPage({ viewport: { width: +width, height: +height }, deviceScaleFactor: 1 });
  page.on("console", (m) => { if (m.type() === "error") console.error("viewer:", m.text()); });
  await page.goto(url, { waitUntil: "load", timeout: 120000 });
  await page.waitForSelector("canvas", { timeout: 120000 });
  // The viewer ingests the recording a frame at a time (slow in software WebGL) and follows the
  // newest data: wait SETTLE seconds, then until two pictures 5 s apart are identical (all
  // data in, nothing moving), at most 10 minutes.
  await page.waitForTimeout(+settle * 1000);
  let last = null;
  const deadline = Date.now() + 600000;
  for (;;) {
    const png = await page.screenshot({ timeout: 180000 });
    if (last && png.equals(last)) break;
    if (Date.now() > deadline) {
      console.error("screenshot: the view did not settle in 10 minutes; writing the last picture");
      break;
    }
    last = png;
    await page.waitForTimeout(5000);
  }
  writeFileSync(out, last);
  console.log(`wrote ${out}`);
} finally {
  await browser.close();
}
