// Runs the Khronos glTF-Validator on one .glb and prints its report's counts; exits 1 on any
// error. usage: node validate.js FILE.glb  (NODE_PATH points at the npm install of gltf-validator)
const fs = require('fs');
const validator = require('gltf-validator');
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, { maxIssues: 50 }).then((report) => {
  const i = report.issues;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  for (const m of i.messages) if (m.severity <= 1) console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code}: ${m.message} (${m.pointer || ''})`);
  process.exit(i.numErrors === 0 ? 0 : 1);
}).catch((e) => { console.error(`${file}: ${e}`); process.exit(2); });
