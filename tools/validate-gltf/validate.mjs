// Runs the Khronos glTF Validator on one .glb or .gltf file.
//
// Usage: node tools/validate-gltf/validate.mjs FILE [--json]
// Prints the counts of errors, warnings, infos and hints, then each message;
// with --json, prints the whole report instead. Exits 1 when the report has
// errors, 2 when the file could not be read or validated, 0 otherwise.
// External resources (buffers, images beside a .gltf) are loaded from FILE's folder.
import fs from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const SEVERITY = ["error", "warning", "info", "hint"];

async function main(argv) {
  const args = argv.filter((a) => a !== "--json");
  const asJson = args.length !== argv.length;
  if (args.length !== 1) {
    console.error("usage: node validate.mjs FILE [--json]");
    return 2;
  }
  const file = path.resolve(args[0]);
  const bytes = new Uint8Array(await fs.readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
        (data) => new Uint8Array(data),
      ),
  });
  const issues = report.issues;
  if (asJson) {
    console.log(JSON.stringify(report, null, 2));
  } else {
    console.log(
      `${path.basename(file)}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
        `${issues.numInfos} infos, ${issues.numHints} hints (glTF Validator ${validator.version()})`,
    );
    for (const m of issues.messages) {
      console.log(`  ${SEVERITY[m.severity] ?? m.severity} ${m.code} at ${m.pointer ?? m.offset ?? "-"}: ${m.message}`);
    }
  }
  return issues.numErrors > 0 ? 1 : 0;
}

main(process.argv.slice(2)).then(
  (code) => process.exit(code),
  (err) => {
    console.error(`validate.mjs: ${err}`);
    process.exit(2);
  },
);
