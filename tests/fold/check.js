// Reads FOLD files this program wrote with the FOLD reference library (npm `fold`) and checks
// that the library sees what the file means: one valley, three mountains, a boundary, and the
// same four faces when it rebuilds them from the edges alone. Run by .ci/run:
//   NODE_PATH=<dir with fold installed>/node_modules node tests/fold/check.js FILE.fold…
const fs = require('fs');
const FOLD = require('fold');

function canonical(face) {
  // A face as a cycle: rotate its smallest vertex to the front.
  const k = face.indexOf(Math.min(...face));
  return face.slice(k).concat(face.slice(0, k)).join(',');
}

let failures = 0;
for (const file of process.argv.slice(2)) {
  const fold = JSON.parse(fs.readFileSync(file, 'utf8'));
  const problems = [];
  if (fold.file_spec !== 1.2) problems.push(`file_spec ${fold.file_spec}`);
  if (FOLD.filter.valleyEdges(fold).length !== 1) problems.push('not one valley edge');
  if (FOLD.filter.mountainEdges(fold).length !== 3) problems.push('not three mountain edges');
  if (FOLD.filter.boundaryEdges(fold).length < 4) problems.push('fewer than four boundary edges');
  const rebuilt = FOLD.convert.deepCopy(fold);
  delete rebuilt.faces_vertices;
  FOLD.convert.edges_vertices_to_faces_vertices(rebuilt);
  const theirs = new Set(rebuilt.faces_vertices.map(canonical));
  for (const face of fold.faces_vertices) {
    if (!theirs.has(canonical(face))) problems.push(`face ${face} is not among the library's ${[...theirs].join(' | ')}`);
  }
  if (fold.edges_foldAngle.length !== fold.edges_vertices.length) problems.push('edges_foldAngle length');
  // The outline has no fold angle (null), the creases theirs: Origami Simulator draws a line as
  // faint as its angle is small.
  if (!FOLD.filter.boundaryEdges(fold).every((e) => fold.edges_foldAngle[e] === null)) problems.push('a boundary edge has a fold angle');
  if (!FOLD.filter.mountainEdges(fold).concat(FOLD.filter.valleyEdges(fold)).every((e) => Number.isFinite(fold.edges_foldAngle[e]))) problems.push('a crease has no fold angle');
  if (!Number.isFinite(fold['origami_crawl:beta_deg']) || !/^folded at β = /.test(fold.frame_title)) problems.push('no β recorded');
  console.log(`${file}: ${problems.length ? 'FAIL ' + problems.join('; ') : 'ok'} (${fold.vertices_coords.length} vertices, ${fold.edges_vertices.length} edges, ${fold.faces_vertices.length} faces)`);
  failures += problems.length ? 1 : 0;
}
process.exit(failures ? 1 : 0);
