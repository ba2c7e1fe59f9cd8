#!/usr/bin/env node
// Cross-checks mipfit's KTX2 files with an independent reader, ktx-parse (npm).
//
// Based on: SPEC §5 and the layout documented in crates/mipfit-io/src/ktx2_write.rs.
// For each file: ktx-parse must read it; the header, DFD, level sizes and mipfit keys must be
// what mipfit writes (vkFormat 109 chains; vkFormat 100 for `.k.ktx2` companions; vkFormat
// 109 with the companion keys for `.aniso.ktx2`); and
// ktx-parse's own writer, given what it read, must reproduce the file byte for byte (an
// independent implementation of the same KTX2 layout rules: level index, DFD, sorted KVD,
// alignment, smallest level first).
//
// Usage: node tools/ktx/check-ktx-parse.mjs FILE.ktx2...   (after `npm ci` in tools/ktx)
// Exit: 0 all files pass, 1 a file has problems, 2 usage or ktx-parse missing.

import { readFileSync } from 'node:fs';

let ktx;
try {
	ktx = await import('ktx-parse');
} catch (e) {
	console.error(`check-ktx-parse: cannot load ktx-parse (run 'npm ci' in tools/ktx): ${e.message}`);
	process.exit(2);
}

const files = process.argv.slice(2);
if (files.length === 0) {
	console.error('usage: node check-ktx-parse.mjs FILE.ktx2...');
	process.exit(2);
}

const decoder = new TextDecoder();
const text = (v) => (typeof v === 'string' ? v : decoder.decode(v).replace(/\0$/, ''));
const FLOAT_SIGNED = 0xc0; // KHR_DF_SAMPLE_DATATYPE_FLOAT | KHR_DF_SAMPLE_DATATYPE_SIGNED
const NEG_ONE = -1082130432; // 0xBF800000 (-1.0f) read as int32
const POS_ONE = 1065353216; // 0x3F800000 (1.0f)

function check(path) {
	const problems = [];
	const bytes = new Uint8Array(readFileSync(path));
	let c;
	try {
		c = ktx.read(bytes);
	} catch (e) {
		return [`ktx-parse cannot read it: ${e.message}`];
	}
	// Companions: `.k.ktx2` (content k, vkFormat 100) and `.aniso.ktx2` (content anisotropy,
	// vkFormat 109, rgba = (d_x, d_y, s, 0)); both carry only the companion keys.
	const content = text(c.keyValue['mipfit.content'] ?? '');
	const isK = content === 'k';
	const isCompanion = isK || content === 'anisotropy';
	const format = isK ? 100 : 109;
	const channels = isK ? 1 : 4;
	const texel = 4 * channels;
	const expect = (what, got, want) => {
		if (got !== want) problems.push(`${what} is ${got}, expected ${want}`);
	};

	expect('vkFormat', c.vkFormat, format);
	expect('typeSize', c.typeSize, 4);
	expect('pixelDepth', c.pixelDepth, 0);
	expect('layerCount', c.layerCount, 0);
	expect('faceCount', c.faceCount, 1);
	expect('supercompressionScheme', c.supercompressionScheme, 0);
	const full = Math.floor(Math.log2(Math.max(c.pixelWidth, c.pixelHeight))) + 1;
	expect('levelCount', c.levelCount, full);
	expect('number of levels', c.levels.length, full);
	c.levels.forEach((level, i) => {
		const w = Math.max(1, c.pixelWidth >> i);
		const h = Math.max(1, c.pixelHeight >> i);
		expect(`level ${i} byte length`, level.levelData.byteLength, w * h * texel);
		expect(`level ${i} uncompressed byte length`, Number(level.uncompressedByteLength), w * h * texel);
		if ((level.levelData.byteOffset - bytes.byteOffset) % 16 !== 0 && texel === 16) {
			problems.push(`level ${i} is not 16-byte aligned`);
		}
	});

	const dfd = c.dataFormatDescriptor[0];
	expect('DFD colorModel', dfd.colorModel, 1);
	expect('DFD colorPrimaries', dfd.colorPrimaries, 1);
	expect('DFD transferFunction', dfd.transferFunction, 1);
	expect('DFD flags', dfd.flags, 0);
	expect('DFD bytesPlane0', dfd.bytesPlane[0], texel);
	expect('DFD samples', dfd.samples.length, channels);
	const ids = [0, 1, 2, 15];
	dfd.samples.forEach((s, i) => {
		expect(`sample ${i} bitOffset`, s.bitOffset, 32 * i);
		expect(`sample ${i} bitLength`, s.bitLength, 31);
		expect(`sample ${i} channelType`, s.channelType, ids[i] | FLOAT_SIGNED);
		expect(`sample ${i} sampleLower`, s.sampleLower, NEG_ONE);
		expect(`sample ${i} sampleUpper`, s.sampleUpper, POS_ONE);
	});

	const need = isCompanion
		? ['KTXorientation', 'KTXwriter', 'mipfit.content', 'mipfit.version']
		: ['KTXorientation', 'KTXwriter', 'mipfit.error', 'mipfit.input', 'mipfit.ks', 'mipfit.method', 'mipfit.power', 'mipfit.version'];
	for (const key of need) {
		if (!(key in c.keyValue)) problems.push(`key ${key} is missing`);
	}
	expect('KTXorientation', text(c.keyValue.KTXorientation ?? ''), 'rd');
	if (!text(c.keyValue.KTXwriter ?? '').startsWith('mipfit ')) {
		problems.push(`KTXwriter is '${text(c.keyValue.KTXwriter ?? '')}', expected 'mipfit <version>'`);
	}
	if (!isCompanion) {
		const ks = text(c.keyValue['mipfit.ks'] ?? '');
		if (ks !== 'per-texel' && !Number.isFinite(Number(ks))) problems.push(`mipfit.ks is '${ks}'`);
	}

	// ktx-parse's writer lays out what it read: it must give back the same bytes.
	const again = ktx.write(c, { keepWriter: true });
	if (again.byteLength !== bytes.byteLength) {
		problems.push(`ktx-parse re-writes it as ${again.byteLength} bytes, not ${bytes.byteLength}`);
	} else {
		const at = again.findIndex((b, i) => b !== bytes[i]);
		if (at >= 0) problems.push(`ktx-parse re-writes it differently from byte ${at} on`);
	}
	return problems;
}

let failed = 0;
for (const path of files) {
	const problems = check(path);
	if (problems.length === 0) {
		const c = ktx.read(new Uint8Array(readFileSync(path)));
		console.log(`OK ${path}: vkFormat ${c.vkFormat}, ${c.pixelWidth}x${c.pixelHeight}, ${c.levelCount} levels`);
	} else {
		failed++;
		for (const p of problems) console.log(`FAIL ${path}: ${p}`);
	}
}
process.exit(failed ? 1 : 0);
