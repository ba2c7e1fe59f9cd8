#!/usr/bin/env node
// Loads a glTF/GLB in three.js (GLTFLoader + KTX2Loader) in headless Chromium and prints, as one
// JSON object on stdout, what three made of its KTX2 textures and whether a frame rendered.
//
// Usage: node tools/web/three-check.mjs FILE.glb|FILE.gltf [--max-report N]
//   (after `npm ci` in tools/web; needs the system `chromium`, or CHROMIUM=/path/to/it)
//
// A local http server on 127.0.0.1 (an ephemeral port) serves the file's directory under
// /model/ and node_modules/three under /three/; nothing else is reached. The page:
// - makes a WebGL2 renderer (swiftshader), records which compressed formats KTX2Loader's
//   detectSupport found (`native_support`), then turns every one off so that the Basis
//   transcoder writes RGBA32 (uncompressed RGBA8 levels that can be compared texel by texel);
// - loads the file with GLTFLoader + KTX2Loader (transcoder from three/examples/jsm/libs/basis);
// - every material's class and anisotropy factors (`materials`);
// - for every material texture slot (anisotropyMap included): the texture class, the number of mipmaps, the size and
//   format, and for each level of at most N×N texels (default 8) the transcoded RGBA (`cpu`)
//   and the same level read back from the GPU texture after the frame (`gpu`, through a
//   framebuffer bound to that level: what was uploaded);
// - renders one frame of the scene, framed by its bounding box, and counts the canvas pixels
//   that differ from the clear colour (`render.lit`).
// Exit: 0 the page finished (the JSON says what it found), 1 the page failed (JSON with
// "error"), 2 usage, missing chromium or node_modules.

import http from 'node:http';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileUnder, launch, requireTools, threeDir, types } from './browser.mjs';

const args = process.argv.slice(2);
let file = null;
let maxReport = 8;
for (let i = 0; i < args.length; i++) {
	if (args[i] === '--max-report') maxReport = Number(args[++i]);
	else if (file === null) file = args[i];
	else file = undefined;
}
if (!file || !(maxReport >= 1)) {
	console.error('usage: node three-check.mjs FILE.glb|FILE.gltf [--max-report N]');
	process.exit(2);
}
const { puppeteer, chromium } = await requireTools('three-check');

const modelDir = path.resolve(path.dirname(file));
const modelName = path.basename(file);

const page = `<!doctype html>
<html><head><meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
  "three/addons/": "/three/examples/jsm/"}}</script></head>
<body style="margin:0"><script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { KTX2Loader } from 'three/addons/loaders/KTX2Loader.js';
const MAX = ${maxReport};
const W = 128, H = 128;
async function run() {
	const canvas = document.createElement('canvas');
	canvas.width = W; canvas.height = H;
	document.body.appendChild(canvas);
	const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
	renderer.setPixelRatio(1);
	renderer.setSize(W, H, false);
	const gl = renderer.getContext();
	const out = {
		three: THREE.REVISION,
		webgl2: typeof WebGL2RenderingContext !== 'undefined' && gl instanceof WebGL2RenderingContext,
		gl_renderer: (() => {
			const d = gl.getExtension('WEBGL_debug_renderer_info');
			return d ? gl.getParameter(d.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
		})(),
	};
	const ktx2 = new KTX2Loader().setTranscoderPath('/three/examples/jsm/libs/basis/').detectSupport(renderer);
	out.native_support = { ...ktx2.workerConfig };
	for (const k of Object.keys(ktx2.workerConfig)) {
		if (k.endsWith('Supported')) ktx2.workerConfig[k] = false;
	}
	const gltf = await new GLTFLoader().setKTX2Loader(ktx2).loadAsync('/model/${encodeURIComponent(modelName)}');
	const materials = await gltf.parser.getDependencies('material');
	// A file without a scene (materials only): a unit quad shows its first material.
	let scene = gltf.scene;
	if (!scene) {
		scene = new THREE.Scene();
		if (materials[0]) scene.add(new THREE.Mesh(new THREE.PlaneGeometry(1, 1), materials[0]));
	}
	const box = new THREE.Box3().setFromObject(scene);
	const centre = box.getCenter(new THREE.Vector3());
	const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-3);
	const camera = new THREE.PerspectiveCamera(45, W / H, radius / 100, radius * 100);
	// From above and in front: a plane in any axis plane is seen face-on enough.
	camera.position.copy(centre).add(new THREE.Vector3(0.5, 1.5, 2).normalize().multiplyScalar(radius * 2.5));
	camera.lookAt(centre);
	scene.add(new THREE.AmbientLight(0xffffff, 1.0));
	const sun = new THREE.DirectionalLight(0xffffff, 2.0);
	sun.position.set(1, 2, 3);
	scene.add(sun);
	// Magenta, which the model does not show: \`drawn\` counts the pixels the model covers.
	renderer.setClearColor(0xff00ff, 1);
	renderer.render(scene, camera);
	const px = new Uint8Array(W * H * 4);
	gl.bindFramebuffer(gl.FRAMEBUFFER, null);
	gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, px);
	let drawn = 0, lit = 0;
	for (let i = 0; i < W * H; i++) {
		const [r, g, b] = px.subarray(4 * i, 4 * i + 3);
		if (r === 255 && g === 0 && b === 255) continue;
		drawn++;
		if (r + g + b > 30) lit++;
	}
	out.render = { width: W, height: H, drawn, lit, gl_error: gl.getError() };

	// The GPU's copy of level l of a texture (RGBA8 read back through a framebuffer).
	function gpuLevel(tex, l, w, h) {
		const t = renderer.properties.get(tex).__webglTexture;
		if (!t) return null;
		const fb = gl.createFramebuffer();
		gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
		gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, t, l);
		let data = null;
		if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) === gl.FRAMEBUFFER_COMPLETE) {
			data = new Uint8Array(w * h * 4);
			gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
		}
		gl.bindFramebuffer(gl.FRAMEBUFFER, null);
		gl.deleteFramebuffer(fb);
		return data ? Array.from(data) : null;
	}
	const formatName = (f) => Object.keys(THREE).find((k) => k.endsWith('Format') && THREE[k] === f) ?? String(f);
	// Each material's class and its KHR_materials_anisotropy factors (three's names).
	out.materials = materials.map((m) => ({
		type: m.type,
		anisotropy: m.anisotropy ?? null,
		anisotropy_rotation: m.anisotropyRotation ?? null,
	}));
	out.textures = [];
	materials.forEach((m, mi) => {
		for (const slot of ['normalMap', 'roughnessMap', 'metalnessMap', 'aoMap', 'map', 'emissiveMap', 'anisotropyMap']) {
			const tex = m[slot];
			if (!tex) continue;
			const e = {
				material: mi, slot, class: tex.constructor.name,
				compressed: !!tex.isCompressedTexture,
				width: tex.image?.width, height: tex.image?.height,
				format: tex.format, format_name: formatName(tex.format),
				mipmaps: tex.mipmaps?.length ?? 0,
				generate_mipmaps: tex.generateMipmaps, min_filter: tex.minFilter,
				levels: [],
			};
			if (tex.isCompressedTexture) {
				tex.mipmaps.forEach((mip, l) => {
					if (mip.width > MAX || mip.height > MAX) return;
					e.levels.push({
						level: l, width: mip.width, height: mip.height,
						cpu: Array.from(mip.data),
						gpu: tex.format === THREE.RGBAFormat ? gpuLevel(tex, l, mip.width, mip.height) : null,
					});
				});
			}
			out.textures.push(e);
		}
	});
	out.gl_error = gl.getError();
	return out;
}
run().then((r) => { window.__result = r; }, (e) => { window.__result = { error: String(e && e.stack || e) }; });
</script></body></html>`;

const server = http.createServer(async (req, res) => {
	try {
		const url = new URL(req.url, 'http://127.0.0.1');
		const p = decodeURIComponent(url.pathname);
		let full = null;
		if (p === '/favicon.ico') {
			res.writeHead(204);
			res.end();
			return;
		} else if (p === '/' || p === '/index.html') {
			res.writeHead(200, { 'content-type': 'text/html' });
			res.end(page);
			return;
		} else if (p.startsWith('/model/')) {
			full = await fileUnder(modelDir, p.slice('/model/'.length));
		} else if (p.startsWith('/three/')) {
			full = await fileUnder(threeDir, p.slice('/three/'.length));
		}
		if (full === null) {
			res.writeHead(404);
			res.end();
			return;
		}
		const body = await readFile(full);
		res.writeHead(200, {
			'content-type': types[path.extname(full)] ?? 'application/octet-stream',
		});
		res.end(body);
	} catch (e) {
		res.writeHead(500);
		res.end(String(e));
	}
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const port = server.address().port;

let browser;
let code = 0;
const log = [];
try {
	browser = await launch(puppeteer, chromium);
	const tab = await browser.newPage();
	tab.on('console', (m) => log.push(`${m.type()}: ${m.text()}`));
	tab.on('pageerror', (e) => log.push(`pageerror: ${e.message}`));
	tab.on('requestfailed', (r) => log.push(`requestfailed: ${r.url()}`));
	await tab.goto(`http://127.0.0.1:${port}/`);
	await tab.waitForFunction('window.__result !== undefined', { timeout: 60000, polling: 100 });
	const result = await tab.evaluate('window.__result');
	result.file = file;
	result.console = log;
	if (result.error) code = 1;
	console.log(JSON.stringify(result));
} catch (e) {
	console.log(JSON.stringify({ file, error: String(e?.stack ?? e), console: log }));
	code = 1;
} finally {
	await browser?.close().catch(() => {});
	server.close();
}
process.exit(code);
