"""Image files in and out: the one package that reads and writes images, which every other
part (outputs, textures, environments, the reference metrics, animate, batch, serve, the
commands) calls. It imports no room above it; OpenEXR and tifffile are imported only when an
.exr or a TIFF is read or written.

- `read.py`: reading PNG (16 bits kept), JPEG, TGA, BMP, DDS and WebP through Pillow, and
  TIFF and OpenEXR by extension; the file's kind and header checked first; `probe`.
- `write.py`: the write(tmp) functions by extension -- a render's 8-bit image, 16-bit PNG,
  depth, texture maps (PNG, JPEG, TGA, BMP, WebP, DDS raw/BC1/BC3) -- and the name checks.
- `encode.py`: the pixels' encoders (PNG level: fpng or zlib; JPEG/WebP/AVIF quality), one
  encoder per option, so the bytes are the same on every install.
- `png.py`: the hand-written PNG encoder (8/16 bits, 1-4 channels, in bands).
- `exr.py`: OpenEXR (the optional `exr` extra): frames written and read, maps, environments.
- `hdr.py`: Radiance .hdr (RGBE) environments, bounded by their header.
- `tiff.py`: TIFF maps through tifffile (8/16/32-bit, float).
- `images.py`: what readers give (`LoadedImage`, `ImageInfo`) and take (`Limits`).
- `bands.py`: the row-band size of whole-image work.

Writing a file in place (temp file, rename, streams, every output of a command together) is
output.py's; this package makes the bytes."""
