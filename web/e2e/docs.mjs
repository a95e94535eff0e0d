// adviser browser tests: the book at /docs, as a reader of the quick start
// meets it. The study server serves `target/book` (`cargo xtask docs`); the
// page runs under the book's own Content-Security-Policy without a
// violation or a console error, its sidebar leads to the quick start, its
// search finds a study-file key's page, and the quick start's first steps (a
// pilot link from the banner, the researcher page) work as it says.

import fs from "node:fs";
import path from "node:path";
import { startServer } from "./serve.mjs";

export async function docsFlow({ browser, root, site, check, shot }) {
  console.log("--- the book at /docs");
  const book = path.join(root, "target/book");
  if (!fs.existsSync(path.join(book, "index.html"))) {
    check(false, "the book is built (cargo xtask docs) before the browser tests");
    return;
  }
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/docs-"));
  const studyFile = path.join(root, "assets/studies/burger-study.toml");
  const { srv, base, banner } = await startServer({ root, site, studyFile, dataDir, args: ["--docs", book] });
  const errors = [];
  const page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.addInitScript(() => {
    window.cspViolations = [];
    document.addEventListener("securitypolicyviolation", (e) => window.cspViolations.push(`${e.violatedDirective} ${e.blockedURI}`));
  });
  try {
    await page.goto(`${base}/docs`);
    check(page.url().endsWith("/docs/"), `/docs goes to /docs/ (${page.url()})`);
    await page.waitForSelector("#mdbook-sidebar, .sidebar", { timeout: 10000 });
    check((await page.title()).includes("adviser"), `the book's title names adviser (${await page.title()})`);
    await shot(page, "book");
    // The sidebar leads to the quick start.
    await page.click("text=From a fresh clone to the first participant");
    await page.waitForSelector("h1:has-text('From a fresh clone to the first participant')", { timeout: 10000 });
    check(page.url().endsWith("/docs/study/quickstart.html"), `the sidebar opens the quick start (${page.url()})`);
    const text = await page.textContent("main");
    check(text.includes("cargo xtask serve") && text.includes("pilot link"), "the quick start shows the main command and the pilot links");
    // The search finds a study-file key on its reference page.
    await page.keyboard.press("s");
    await page.waitForSelector("#mdbook-searchbar, #searchbar", { timeout: 10000 });
    // mdBook searches on key presses, so type rather than fill.
    await page.locator("#mdbook-searchbar, #searchbar").pressSequentially("trusted_proxies", { delay: 20 });
    await page.waitForFunction(() => {
      const r = document.querySelector("#mdbook-searchresults, #searchresults");
      return r && /Behind a proxy/.test(r.textContent);
    }, null, { timeout: 10000 });
    check(true, "the book's search finds trusted_proxies in Deploy, Behind a proxy");
    const violations = await page.evaluate(() => window.cspViolations);
    check(violations.length === 0, `the book runs under its Content-Security-Policy ${violations.length ? JSON.stringify(violations) : ""}`);
    check(errors.length === 0, `the book: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);

    // The quick start's next steps: a pilot link of the banner opens the consent page; the researcher page asks for the token.
    const link = banner.match(/(http:\/\/[0-9.:]+\/\?pilot=[0-9a-f]+&condition=[a-z-]+)/);
    check(Boolean(link), "the banner prints pilot links, as the quick start says");
    if (link) {
      await page.goto(link[1]);
      await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
      check(true, "a pilot link opens the consent page");
    }
    await page.goto(`${base}/researcher`);
    await page.waitForSelector("#token", { timeout: 10000 });
    check(true, "the researcher page asks for the token");
  } finally {
    await page.close();
    srv.kill("SIGTERM");
    fs.rmSync(dataDir, { recursive: true, force: true });
  }
}
