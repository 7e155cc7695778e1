#!/usr/bin/env node
// Runs the Khronos glTF validator (npm package gltf-validator, installed by scripts/setup into the
// checkout's .tools/) on one .glb or .gltf file and prints its report as JSON on stdout. Exit status:
// 0 when the report has no errors, 1 when it has some, 2 for bad usage or an unreadable file, 3 when the
// validator is not installed (run scripts/setup). The test suite calls this (gltf_export_test.cpp).
import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const tools = process.env.FACESTATION_TOOLS || join(here, '..', '.tools');

const file = process.argv[2];
if (!file || process.argv.length > 3) {
    console.error('usage: validate-gltf.mjs FILE.glb');
    process.exit(2);
}

let validator;
try {
    // Resolve from .tools/ rather than beside this script: the package is project-local, not global.
    validator = createRequire(join(resolve(tools), 'package.json'))('gltf-validator');
} catch (e) {
    console.error(`validate-gltf: the npm package gltf-validator is not installed in ${tools}: run scripts/setup`);
    process.exit(3);
}

let bytes;
try {
    bytes = new Uint8Array(readFileSync(file));
} catch (e) {
    console.error(`validate-gltf: cannot read ${file}: ${e.message}`);
    process.exit(2);
}

try {
    const report = await validator.validateBytes(bytes, { uri: file, maxIssues: 0, writeTimestamp: false });
    console.log(JSON.stringify(report, null, 2));
    process.exit(report.issues.numErrors === 0 ? 0 : 1);
} catch (e) {
    // A rejected promise: the validator could not even tell the format (not glTF / GLB).
    console.error(`validate-gltf: ${file}: ${e}`);
    process.exit(2);
}
