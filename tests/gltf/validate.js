#!/usr/bin/env node
// validate.js — run the Khronos glTF validator (npm gltf-validator, installed
// in tools/node_modules) on each file given; print every error, warning and
// info message; exit 1 if any file has an error or a warning (infos and hints
// are printed but allowed), 2 on usage errors.
//   node tests/gltf/validate.js FILE.glb [FILE.gltf ...]
'use strict';
const fs = require('fs');
const path = require('path');

let validator;
try {
  validator = require(path.join(__dirname, '..', '..', 'tools', 'node_modules', 'gltf-validator'));
} catch (e) {
  validator = require('gltf-validator');
}

const SEVERITY = ['error', 'warning', 'info', 'hint'];

async function validate(file) {
  const buf = fs.readFileSync(file);
  const report = await validator.validateBytes(new Uint8Array(buf), {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  const iss = report.issues;
  for (const m of iss.messages) {
    console.log(`  ${SEVERITY[m.severity] || m.severity}: ${m.code}: ${m.message} (${m.pointer || m.offset || ''})`);
  }
  const info = report.info || {};
  console.log(`${file}: ${iss.numErrors} errors, ${iss.numWarnings} warnings, ${iss.numInfos} infos, ` +
              `${iss.numHints} hints` +
              (info.totalVertexCount !== undefined ? `; ${info.totalVertexCount} vertices, ${info.totalTriangleCount} triangles, ` +
               `animations ${info.animationCount}, skins ${info.hasSkins}, morph targets ${info.hasMorphTargets}` : ''));
  return iss.numErrors + iss.numWarnings;
}

(async () => {
  const files = process.argv.slice(2);
  if (!files.length) {
    console.error('usage: node validate.js FILE.glb|FILE.gltf ...');
    process.exit(2);
  }
  let bad = 0;
  for (const f of files) {
    try {
      if (await validate(f)) bad++;
    } catch (e) {
      console.log(`${f}: cannot validate: ${e}`);
      bad++;
    }
  }
  if (bad) console.log(`FAILED: ${bad} of ${files.length} file(s) with errors or warnings`);
  else console.log(`ok: ${files.length} file(s), 0 errors, 0 warnings`);
  process.exit(bad ? 1 : 0);
})();
