// The dance as files: .glb and .bvh made by the server (POST v1/export), .npy made here.
import { FLOATS_PER_FRAME, JOINTS } from './dance.js';
import { authHeaders, errorFromResponse } from './protocol.js';

function save(blob, name) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement('a');
  link.href = url;
  link.download = name;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// NPY format 1.0: magic, version, a little-endian uint16 header length, a Python dict literal
// padded with spaces to a multiple of 64 bytes (newline last), then the data, C order.
function npyBlob(values, shape) {
  const dict = `{'descr': '<f4', 'fortran_order': False, 'shape': (${shape.join(', ')}), }`;
  const unpadded = 10 + dict.length + 1;
  const header = `${dict}${' '.repeat((64 - (unpadded % 64)) % 64)}\n`;
  const bytes = new Uint8Array(10 + header.length + values.length * 4);
  bytes.set([0x93, 0x4e, 0x55, 0x4d, 0x50, 0x59, 1, 0]);  // \x93NUMPY 1.0
  const view = new DataView(bytes.buffer);
  view.setUint16(8, header.length, true);
  for (let i = 0; i < header.length; ++i) bytes[10 + i] = header.charCodeAt(i);
  const offset = 10 + header.length;
  for (let i = 0; i < values.length; ++i) view.setFloat32(offset + 4 * i, values[i], true);
  return new Blob([bytes], { type: 'application/octet-stream' });
}

// The joints as played: (frames, 24, 3) float32.
export function saveNpy(take, baseName) {
  const n = take.framesReceived;
  save(npyBlob(take.frames.subarray(0, n * FLOATS_PER_FRAME), [n, JOINTS, 3]), `${baseName}.npy`);
}

// A .glb or .bvh of the take from the server; throws an Error saying why not.
export async function saveExport(format, take, token, baseName) {
  // The codes give the offline decode (what a later GenerateFromAudio call gives); a stream
  // without codes sends its joints.
  const body = take.codesUp.length > 0 && take.codesUp.length === take.codesDown.length
    ? { codes: { up: take.codesUp, down: take.codesDown } }
    : { joints: { values: Array.from(take.frames.subarray(0, take.framesReceived * FLOATS_PER_FRAME)) } };
  const response = await fetch(`v1/export?format=${format}`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', ...authHeaders(token) },
    body: JSON.stringify(body),
  });
  if (!response.ok) throw new Error(await errorFromResponse(response));
  save(await response.blob(), `${baseName}.${format}`);
}
