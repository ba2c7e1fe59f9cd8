#!/usr/bin/env node
// Opens `mipfit demo`'s web page (OUT/web/index.html) in headless Chromium, saves a screenshot
// and prints, as one JSON object on stdout, what the page reports (window.__demo) and what the
// screenshot shows in each panel.
//
// Usage: node tools/web/demo-check.mjs WEB_DIR --screenshot OUT.png [--size WxH]
//   (after `npm ci` in tools/web; needs the system `chromium`, or CHROMIUM=/path/to/it)
//
// A local http server on 127.0.0.1 (an ephemeral port) serves WEB_DIR. The page imports
// three.js from https://unpkg.com/three@VERSION/ (its importmap); every request to unpkg.com
// is intercepted (page.setRequestInterception) and answered from node_modules/three, whose
// version must be VERSION; any other request off 127.0.0.1 is aborted: nothing outside the
// machine is reached. The page is opened with `?size=WxH` (default 1536x512: three 512x512
// panels), so the canvas has that size in CSS and device pixels.
//
// The screenshot (the whole page, PNG, written to OUT.png) is decoded again in the page and
// its canvas rectangle measured per panel (the page's panels: equal widths, the last taking
// the remainder). A pixel is "floor" when it differs from the page's
// background colour by more than 3 in a channel; in each panel, `floor_top` is the first row
// with floor pixels in at least half of the columns, `far` the band of rows from there down a
// quarter of the way to the bottom (the coarse levels and the glancing highlight), `near` the
// bottom quarter of the panel (level 0). Per band: pixels, floor pixels, mean and variance of
// luminance (Rec. 709 weights on the sRGB bytes / 255), its maximum and 99th percentile, and
// `lit` (floor pixels with luminance above 0.5), and `column_spread` (the variance of the
// column means: how much the band changes across the screen).
// Exit: 0 the page finished (the JSON says what it found), 1 the page failed (JSON with
// "error"), 2 usage, missing chromium or node_modules.

import http from 'node:http';
import { readFile, writeFile } from 'node:fs/promises';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { fileUnder, launch, requireTools, threeDir, types } from './browser.mjs';

const args = process.argv.slice(2);
let dir = null;
let shot = null;
let size = '1536x512';
for (let i = 0; i < args.length; i++) {
	if (args[i] === '--screenshot') shot = args[++i];
	else if (args[i] === '--size') size = args[++i];
	else if (dir === null) dir = args[i];
	else dir = undefined;
}
const sizeMatch = /^(\d+)x(\d+)$/.exec(size ?? '');
if (!dir || !shot || !sizeMatch) {
	console.error('usage: node demo-check.mjs WEB_DIR --screenshot OUT.png [--size WxH]');
	process.exit(2);
}
const [W, H] = [Number(sizeMatch[1]), Number(sizeMatch[2])];
const { puppeteer, chromium } = await requireTools('demo-check');
const threeVersion = JSON.parse(readFileSync(path.join(threeDir, 'package.json'), 'utf8')).version;

const webDir = path.resolve(dir);
const cdn = `https://unpkg.com/three@${threeVersion}/`;

const server = http.createServer(async (req, res) => {
	try {
		const url = new URL(req.url, 'http://127.0.0.1');
		let p = decodeURIComponent(url.pathname);
		if (p === '/') p = '/index.html';
		if (p === '/favicon.ico') {
			res.writeHead(204);
			res.end();
			return;
		}
		const full = await fileUnder(webDir, p.slice(1));
		if (full === null) {
			res.writeHead(404);
			res.end();
			return;
		}
		res.writeHead(200, { 'content-type': types[path.extname(full)] ?? 'application/octet-stream' });
		res.end(await readFile(full));
	} catch (e) {
		res.writeHead(500);
		res.end(String(e));
	}
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const port = server.address().port;
const origin = `http://127.0.0.1:${port}`;

// Measures the screenshot (a PNG as base64) in the page: per panel of the canvas rectangle.
async function measure(png, canvas, background, count) {
	const blob = await (await fetch(`data:image/png;base64,${png}`)).blob();
	const bitmap = await createImageBitmap(blob);
	const c = new OffscreenCanvas(bitmap.width, bitmap.height);
	const ctx = c.getContext('2d');
	ctx.drawImage(bitmap, 0, 0);
	const x0 = Math.round(canvas.x), y0 = Math.round(canvas.y);
	const w = Math.round(canvas.width), h = Math.round(canvas.height);
	const px = ctx.getImageData(x0, y0, w, h).data;
	const lum = (i) => (0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2]) / 255;
	const isFloor = (i) =>
		Math.abs(px[i] - background[0]) > 3 ||
		Math.abs(px[i + 1] - background[1]) > 3 ||
		Math.abs(px[i + 2] - background[2]) > 3;
	const panelW = Math.floor(w / count);
	const panels = [];
	for (let k = 0; k < count; k++) {
		const xa = k * panelW, xb = k === count - 1 ? w : xa + panelW;
		let floorTop = h, floorPixels = 0;
		for (let y = 0; y < h; y++) {
			let n = 0;
			for (let x = xa; x < xb; x++) if (isFloor(4 * (y * w + x))) n++;
			floorPixels += n;
			if (floorTop === h && 2 * n >= xb - xa) floorTop = y;
		}
		const band = (ya, yb) => {
			const v = [];
			const columns = new Array(xb - xa).fill(0);
			let floor = 0, lit = 0;
			for (let y = ya; y < yb; y++) {
				for (let x = xa; x < xb; x++) {
					const i = 4 * (y * w + x);
					const l = lum(i);
					v.push(l);
					columns[x - xa] += l / (yb - ya);
					if (isFloor(i)) {
						floor++;
						if (l > 0.5) lit++;
					}
				}
			}
			const n = v.length || 1;
			const mean = v.reduce((a, b) => a + b, 0) / n;
			const variance = v.reduce((a, b) => a + (b - mean) ** 2, 0) / n;
			const cm = columns.reduce((a, b) => a + b, 0) / (columns.length || 1);
			const columnSpread = columns.reduce((a, b) => a + (b - cm) ** 2, 0) / (columns.length || 1);
			const sorted = Float64Array.from(v).sort();
			return {
				rows: [ya, yb], pixels: v.length, floor, lit, mean, variance,
				max: sorted[sorted.length - 1] ?? 0,
				p99: sorted[Math.floor(0.99 * (sorted.length - 1))] ?? 0,
				column_spread: columnSpread,
			};
		};
		const farEnd = floorTop + Math.floor((h - floorTop) / 4);
		panels.push({
			x: [xa, xb], floor_pixels: floorPixels, floor_top: floorTop,
			far: band(floorTop, farEnd),
			near: band(h - Math.floor(h / 4), h),
		});
	}
	return { screenshot: { width: bitmap.width, height: bitmap.height }, panels };
}

let browser;
let code = 0;
const log = [];
const served = [];
try {
	browser = await launch(puppeteer, chromium);
	const tab = await browser.newPage();
	// Room for the page's header above the canvas.
	await tab.setViewport({ width: W, height: H + 400, deviceScaleFactor: 1 });
	tab.on('console', (m) => log.push(`${m.type()}: ${m.text()}`));
	tab.on('pageerror', (e) => log.push(`pageerror: ${e.message}`));
	tab.on('requestfailed', (r) => log.push(`requestfailed: ${r.url()}`));
	await tab.setRequestInterception(true);
	tab.on('request', async (r) => {
		const url = r.url();
		try {
			if (url.startsWith(cdn)) {
				const full = await fileUnder(threeDir, decodeURIComponent(new URL(url).pathname.slice(`/three@${threeVersion}/`.length)));
				if (full === null) {
					log.push(`unpkg: no ${url} in node_modules/three`);
					await r.respond({ status: 404, headers: { 'access-control-allow-origin': '*' }, body: '' });
					return;
				}
				served.push(url.slice(cdn.length));
				await r.respond({
					status: 200,
					headers: { 'access-control-allow-origin': '*' },
					contentType: types[path.extname(full)] ?? 'application/octet-stream',
					body: await readFile(full),
				});
			} else if (url.startsWith(origin + '/') || url.startsWith('data:') || url.startsWith('blob:')) {
				await r.continue();
			} else {
				log.push(`blocked: ${url}`);
				await r.abort();
			}
		} catch (e) {
			log.push(`interception: ${url}: ${e.message}`);
		}
	});
	await tab.goto(`${origin}/index.html?size=${W}x${H}`);
	await tab.waitForFunction('window.__demo && (window.__demo.ready || window.__demo.error)', {
		timeout: 120000,
		polling: 100,
	});
	const demo = await tab.evaluate(() => JSON.parse(JSON.stringify(window.__demo)));
	const result = { dir, three_node_modules: threeVersion, demo, unpkg_served: served };
	if (demo.error) {
		result.error = demo.error;
		code = 1;
	} else {
		const png = await tab.screenshot({ type: 'png', fullPage: false });
		await writeFile(shot, png);
		result.screenshot_file = shot;
		Object.assign(
			result,
			await tab.evaluate(
				measure,
				Buffer.from(png).toString('base64'),
				demo.canvas,
				demo.background,
				demo.panels.length,
			),
		);
	}
	result.console = log;
	console.log(JSON.stringify(result));
} catch (e) {
	console.log(JSON.stringify({ dir, error: String(e?.stack ?? e), console: log }));
	code = 1;
} finally {
	await browser?.close().catch(() => {});
	server.close();
}
process.exit(code);
