#!/usr/bin/env node
// Validates glTF files with the Khronos glTF validator (gltf-validator, npm).
//
// Usage: node tools/web/validate.mjs FILE.gltf|FILE.glb...   (after `npm ci` in tools/web)
// Prints, per file, the counts of errors, warnings, infos and hints and every error and
// warning (code, pointer, message). External resources are read relative to the file.
// Exit: 0 no file has errors, 1 a file has errors, 2 usage or gltf-validator missing.

import { readFile } from 'node:fs/promises';
import path from 'node:path';

let validator;
try {
	validator = await import('gltf-validator');
} catch (e) {
	console.error(`validate: cannot load gltf-validator (run 'npm ci' in tools/web): ${e.message}`);
	process.exit(2);
}
const validateBytes = validator.validateBytes ?? validator.default?.validateBytes;

const files = process.argv.slice(2);
if (files.length === 0) {
	console.error('usage: node validate.mjs FILE.gltf|FILE.glb...');
	process.exit(2);
}

let failed = false;
for (const file of files) {
	const dir = path.dirname(file);
	const bytes = new Uint8Array(await readFile(file));
	const report = await validateBytes(bytes, {
		uri: path.basename(file),
		maxIssues: 1000,
		externalResourceFunction: async (uri) =>
			new Uint8Array(await readFile(path.join(dir, decodeURIComponent(uri)))),
	});
	const i = report.issues;
	console.log(
		`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`,
	);
	for (const m of i.messages) {
		if (m.severity <= 1) {
			const kind = m.severity === 0 ? 'error' : 'warning';
			console.log(`  ${kind} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
		}
	}
	if (i.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
