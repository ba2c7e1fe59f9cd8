// What the browser checks share (three-check.mjs, demo-check.mjs): finding puppeteer-core,
// node_modules/three and the system chromium (exit 2 with one line when one is missing), the
// content types they serve, resolving a request path inside a folder, and launching headless
// Chromium on swiftshader (WebGL2 without a GPU).

import { stat } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));

/// tools/web/node_modules/three.
export const threeDir = path.join(here, 'node_modules/three');

/// Content types of the files the checks serve.
export const types = {
	'.html': 'text/html',
	'.js': 'text/javascript',
	'.mjs': 'text/javascript',
	'.wasm': 'application/wasm',
	'.glb': 'model/gltf-binary',
	'.gltf': 'model/gltf+json',
	'.ktx2': 'image/ktx2',
	'.png': 'image/png',
	'.jpg': 'image/jpeg',
	'.bin': 'application/octet-stream',
};

/// puppeteer-core, node_modules/three and a chromium (`CHROMIUM`, else /usr/bin/chromium or
/// chromium-browser), or exit 2 naming what is missing (`who` prefixes the line).
export async function requireTools(who) {
	let puppeteer;
	try {
		puppeteer = (await import('puppeteer-core')).default;
	} catch (e) {
		console.error(`${who}: cannot load puppeteer-core (run 'npm ci' in tools/web): ${e.message}`);
		process.exit(2);
	}
	if (!existsSync(path.join(threeDir, 'build/three.module.js'))) {
		console.error(`${who}: node_modules/three is absent (run 'npm ci' in tools/web)`);
		process.exit(2);
	}
	const chromium =
		process.env.CHROMIUM ??
		['/usr/bin/chromium', '/usr/bin/chromium-browser'].find((p) => existsSync(p));
	if (!chromium) {
		console.error(`${who}: no chromium (apt-get install chromium, or set CHROMIUM)`);
		process.exit(2);
	}
	return { puppeteer, chromium };
}

/// The file under `root` that `rel` names, or null (outside it, or not a file).
export async function fileUnder(root, rel) {
	const full = path.join(root, rel);
	if (!full.startsWith(root + path.sep)) return null;
	return (await stat(full).catch(() => null))?.isFile() ? full : null;
}

/// Headless Chromium with WebGL2 on swiftshader (no GPU needed), no sandbox (CI runs as root).
export function launch(puppeteer, chromium) {
	return puppeteer.launch({
		executablePath: chromium,
		headless: true,
		args: [
			'--no-sandbox',
			'--headless=new',
			'--use-angle=swiftshader',
			'--enable-unsafe-swiftshader',
			'--ignore-gpu-blocklist',
			'--no-first-run',
			'--disable-extensions',
		],
	});
}
