// A minimal baseline TIFF writer for browser-test fixtures: multipage, 8-bit grey, uncompressed,
// one strip per page (what fluocast's libtiff-based reader opens as a z stack). Test data only.
import { writeFileSync } from "node:fs";
import { deflateSync } from "node:zlib";

// voxel(x, y, z) -> 0..255
export function writeTiffStack(path, { width, height, depth, voxel }) {
  const pageBytes = width * height;
  const entries = 8;
  const ifdBytes = 2 + entries * 12 + 4;
  const header = 8;
  const total = header + depth * (pageBytes + ifdBytes);
  const buf = Buffer.alloc(total);
  buf.write("II", 0, "latin1");
  buf.writeUInt16LE(42, 2);
  let offset = header;
  let previousNext = 4; // where the offset of the next IFD goes
  for (let z = 0; z < depth; ++z) {
    const dataAt = offset;
    for (let y = 0; y < height; ++y) {
      for (let x = 0; x < width; ++x) buf[dataAt + y * width + x] = voxel(x, y, z) & 0xff;
    }
    const ifdAt = dataAt + pageBytes;
    buf.writeUInt32LE(ifdAt, previousNext);
    buf.writeUInt16LE(entries, ifdAt);
    const tags = [
      [256, 4, width], // ImageWidth (LONG)
      [257, 4, height], // ImageLength
      [258, 3, 8], // BitsPerSample (SHORT)
      [259, 3, 1], // Compression: none
      [262, 3, 1], // Photometric: min-is-black
      [273, 4, dataAt], // StripOffsets
      [278, 4, height], // RowsPerStrip
      [279, 4, pageBytes], // StripByteCounts
    ];
    tags.forEach(([tag, type, value], i) => {
      const at = ifdAt + 2 + i * 12;
      buf.writeUInt16LE(tag, at);
      buf.writeUInt16LE(type, at + 2);
      buf.writeUInt32LE(1, at + 4);
      if (type === 3) buf.writeUInt16LE(value, at + 8);
      else buf.writeUInt32LE(value, at + 8);
    });
    previousNext = ifdAt + 2 + entries * 12;
    buf.writeUInt32LE(0, previousNext);
    offset = ifdAt + ifdBytes;
  }
  writeFileSync(path, buf);
}

// A stack that is slow to read but tiny on disk: every page is the same Deflate-compressed strip
// (stored once), so the server decodes width x height x depth voxels page by page (loading
// progress and cancel tests). voxel(x, y) -> 0..255 for the one plane.
export function writeSharedStripTiffStack(path, { width, height, depth, voxel }) {
  const plane = Buffer.alloc(width * height);
  for (let y = 0; y < height; ++y) {
    for (let x = 0; x < width; ++x) plane[y * width + x] = voxel(x, y) & 0xff;
  }
  const strip = deflateSync(plane, { level: 6 });
  const entries = 8;
  const ifdBytes = 2 + entries * 12 + 4;
  const header = 8;
  const buf = Buffer.alloc(header + strip.length + depth * ifdBytes);
  buf.write("II", 0, "latin1");
  buf.writeUInt16LE(42, 2);
  buf.writeUInt32LE(header + strip.length, 4);
  strip.copy(buf, header);
  for (let z = 0; z < depth; ++z) {
    const ifdAt = header + strip.length + z * ifdBytes;
    buf.writeUInt16LE(entries, ifdAt);
    const tags = [
      [256, 4, width], // ImageWidth (LONG)
      [257, 4, height], // ImageLength
      [258, 3, 8], // BitsPerSample (SHORT)
      [259, 3, 8], // Compression: Adobe Deflate
      [262, 3, 1], // Photometric: min-is-black
      [273, 4, header], // StripOffsets: the one shared strip
      [278, 4, height], // RowsPerStrip
      [279, 4, strip.length], // StripByteCounts
    ];
    tags.forEach(([tag, type, value], i) => {
      const at = ifdAt + 2 + i * 12;
      buf.writeUInt16LE(tag, at);
      buf.writeUInt16LE(type, at + 2);
      buf.writeUInt32LE(1, at + 4);
      if (type === 3) buf.writeUInt16LE(value, at + 8);
      else buf.writeUInt32LE(value, at + 8);
    });
    buf.writeUInt32LE(z + 1 < depth ? ifdAt + ifdBytes : 0, ifdAt + 2 + entries * 12);
  }
  writeFileSync(path, buf);
}
