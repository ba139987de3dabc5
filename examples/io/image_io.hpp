#pragma once
// Image decoding for the examples (the library does no I/O): PNG through libpng and JPEG
// through libjpeg-turbo (Debian's libpng16 and libjpeg62-turbo, both fuzzed continuously
// upstream), binary PGM/PPM (P5/P6) parsed here. An image is decoded from memory into one of
// three forms: 8-bit grey, 8-bit RGB, or raw single-channel samples for depth (8 or 16 bits,
// never rescaled). Grey from RGB is the integer luma (77 R + 150 G + 29 B) >> 8; a JPEG's grey
// is its Y channel (libjpeg's accurate integer IDCT); 16-bit samples read as 8-bit keep their
// high byte. The limits (limits.hpp) hold before any pixel is decoded: at most
// kMaxPixels pixels, and no more than the file can hold (a PGM/PPM holds its samples raw; a
// JPEG cannot code more than kJpegPixelsPerByte pixels a byte). Errors name the file and the
// problem; the output is written only on success.

#include "limits.hpp"

#include <jpeglib.h>
// (after jpeglib.h, which it needs)
#include <jerror.h>
#include <png.h>

#include <cctype>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace posekit_examples {

/// What a decode produces.
enum class ImageForm {
  Grey8,  ///< one byte a pixel
  Rgb8,   ///< three bytes a pixel
  Depth   ///< one sample a pixel, raw: bytes (8-bit files) or host-order uint16 (16-bit files)
};

/// A decoded image: `bytes` holds height rows of width pixels in `form`; `wide` for 16-bit depth.
struct DecodedImage {
  int width = 0, height = 0;
  bool wide = false;
  std::vector<unsigned char> bytes;
};

/// Pixels a JPEG byte can code at most: a JPEG's first DC scan spends at least one bit on each
/// 8 x 8 block of its first component, so a file of n bytes holds at most 512 n pixels.
inline constexpr std::size_t kJpegPixelsPerByte = 512;

namespace detail {

inline unsigned char luma(unsigned r, unsigned g, unsigned b) {
  return static_cast<unsigned char>((r * 77 + g * 150 + b * 29) >> 8);
}

inline bool size_ok(std::size_t w, std::size_t h, const std::string& path, const char* what, std::string& error) {
  if (w == 0 || h == 0 || w * h > kMaxPixels) {
    error = path + ": the " + std::string(what) + " is " + std::to_string(w) + " x " + std::to_string(h) +
            " pixels; a frame holds 1 to " + std::to_string(kMaxPixels);
    return false;
  }
  return true;
}

// ---- PNG (libpng's own API: raw samples, no gamma conversion) ------------------------------
// libpng reports errors by longjmp, so the functions that call it hold trivially destructible
// locals only; the C++ buffers are sized between their two phases.

struct PngSource {
  const unsigned char* data;
  std::size_t left;
  char message[160];
};

extern "C" inline void png_read_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > src->left) png_error(png, "the file ends inside the image data");
  std::memcpy(out, src->data, n);
  src->data += n;
  src->left -= n;
}
extern "C" inline void png_record_error(png_structp png, png_const_charp message) {
  auto* src = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(src->message, sizeof src->message, "%s", message);
  png_longjmp(png, 1);
}
extern "C" inline void png_ignore_warning(png_structp, png_const_charp) {}

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  PngSource source{};
  png_uint_32 width = 0, height = 0;
  std::size_t row_bytes = 0;
  int passes = 1;
  bool wide = false;
};

/// Phase 1: the header, the transforms for `form`, the output size. False with src.message.
inline bool png_begin(PngReader& r, const unsigned char* data, std::size_t size, ImageForm form) {
  r.source = PngSource{data, size, {}};
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r.source, png_record_error, png_ignore_warning);
  if (!r.png) return false;
  r.info = png_create_info_struct(r.png);
  if (!r.info) return false;
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_set_read_fn(r.png, &r.source, png_read_memory);
  png_set_user_limits(r.png, 1u << 16, 1u << 16);
  png_set_chunk_malloc_max(r.png, png_alloc_size_t(1) << 26);  // 64 MiB of ancillary chunks
  png_read_info(r.png, r.info);
  const int colour = png_get_color_type(r.png, r.info), depth = png_get_bit_depth(r.png, r.info);
  if (form == ImageForm::Depth && (colour & PNG_COLOR_MASK_COLOR)) {
    std::snprintf(r.source.message, sizeof r.source.message, "a depth image must have one channel, not colour");
    return false;
  }
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(r.png);
  if (colour == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(r.png);
  if (colour & PNG_COLOR_MASK_ALPHA) png_set_strip_alpha(r.png);
  r.wide = form == ImageForm::Depth && depth == 16;
  if (depth == 16) {
    if (r.wide)
      png_set_swap(r.png);  // host (little-endian) order
    else
      png_set_strip_16(r.png);  // the high byte
  }
  if (form == ImageForm::Rgb8 && !(colour & PNG_COLOR_MASK_COLOR)) png_set_gray_to_rgb(r.png);
  r.passes = png_set_interlace_handling(r.png);
  png_read_update_info(r.png, r.info);
  r.width = png_get_image_width(r.png, r.info);
  r.height = png_get_image_height(r.png, r.info);
  r.row_bytes = png_get_rowbytes(r.png, r.info);
  return true;
}

/// Phase 2: every row (every pass of an interlaced file) into `out` (height x row_bytes).
inline bool png_rows(PngReader& r, unsigned char* out) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  for (int pass = 0; pass < r.passes; ++pass)
    for (png_uint_32 y = 0; y < r.height; ++y) png_read_row(r.png, out + std::size_t(y) * r.row_bytes, nullptr);
  return true;
}

inline bool decode_png(const unsigned char* data, std::size_t size, const std::string& path, const char* what, ImageForm form,
                       DecodedImage& out, std::string& error) {
  PngReader r;
  std::vector<unsigned char> rows;
  bool ok = png_begin(r, data, size, form) && size_ok(r.width, r.height, path, what, error);
  if (ok) {
    rows.resize(std::size_t(r.height) * r.row_bytes);
    ok = png_rows(r, rows.data());
  }
  if (r.png) png_destroy_read_struct(&r.png, r.info ? &r.info : nullptr, nullptr);
  if (!ok) {
    if (error.empty() || r.source.message[0])
      error = path + ": cannot read the " + std::string(what) + " (" + r.source.message + ")";
    return false;
  }
  const std::size_t n = std::size_t(r.width) * r.height;
  const std::size_t channels = r.row_bytes / (std::size_t(r.width) * (r.wide ? 2 : 1));
  DecodedImage image{int(r.width), int(r.height), r.wide, {}};
  if (form == ImageForm::Grey8 && channels == 3) {
    image.bytes.resize(n);
    for (std::size_t i = 0; i < n; ++i) image.bytes[i] = luma(rows[3 * i], rows[3 * i + 1], rows[3 * i + 2]);
  } else {
    image.bytes = std::move(rows);
  }
  out = std::move(image);
  return true;
}

// ---- JPEG (libjpeg-turbo) ------------------------------------------------------------------

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool truncated;  ///< libjpeg warned that the data ended early (it pads the rest)
};
extern "C" inline void jpeg_record_error(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
extern "C" inline void jpeg_note_message(j_common_ptr cinfo, int level) {
  if (level < 0 && cinfo->err->msg_code == JWRN_JPEG_EOF) reinterpret_cast<JpegError*>(cinfo->err)->truncated = true;
}

struct JpegReader {
  jpeg_decompress_struct cinfo;
  JpegError error;
  bool created = false;
};

/// Phase 1: the header and the output colour space; false with error.message.
inline bool jpeg_begin(JpegReader& r, const unsigned char* data, std::size_t size, ImageForm form) {
  r.cinfo.err = jpeg_std_error(&r.error.manager);
  r.error.manager.error_exit = jpeg_record_error;
  r.error.manager.emit_message = jpeg_note_message;
  r.error.message[0] = '\0';
  r.error.truncated = false;
  if (setjmp(r.error.jump)) return false;
  jpeg_create_decompress(&r.cinfo);
  r.created = true;
  jpeg_mem_src(&r.cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(&r.cinfo, TRUE);
  if (form == ImageForm::Depth) {
    std::snprintf(r.error.message, sizeof r.error.message, "a depth image cannot be a JPEG (lossy)");
    return false;
  }
  r.cinfo.out_color_space = form == ImageForm::Grey8 ? JCS_GRAYSCALE : JCS_RGB;
  r.cinfo.dct_method = JDCT_ISLOW;
  return true;
}

/// Phase 2: decode every scanline into `out` (output_height x output_width x components).
inline bool jpeg_rows(JpegReader& r, unsigned char* out, std::size_t row_bytes) {
  if (setjmp(r.error.jump)) return false;
  while (r.cinfo.output_scanline < r.cinfo.output_height) {
    JSAMPROW row = out + std::size_t(r.cinfo.output_scanline) * row_bytes;
    jpeg_read_scanlines(&r.cinfo, &row, 1);
  }
  jpeg_finish_decompress(&r.cinfo);
  return true;
}

inline bool jpeg_start(JpegReader& r) {
  if (setjmp(r.error.jump)) return false;
  jpeg_start_decompress(&r.cinfo);
  return true;
}

inline bool decode_jpeg(const unsigned char* data, std::size_t size, const std::string& path, const char* what, ImageForm form,
                        DecodedImage& out, std::string& error) {
  JpegReader r;
  std::vector<unsigned char> pixels;
  bool ok = jpeg_begin(r, data, size, form) && size_ok(r.cinfo.image_width, r.cinfo.image_height, path, what, error);
  if (ok && std::size_t(r.cinfo.image_width) * r.cinfo.image_height > kJpegPixelsPerByte * size + 65536) {
    error = path + ": the " + std::string(what) + " is truncated (" + std::to_string(r.cinfo.image_width) + " x " +
            std::to_string(r.cinfo.image_height) + " pixels cannot be coded in " + std::to_string(size) + " bytes)";
    ok = false;
  }
  ok = ok && jpeg_start(r);
  const std::size_t row_bytes = ok ? std::size_t(r.cinfo.output_width) * std::size_t(r.cinfo.output_components) : 0;
  if (ok) {
    pixels.resize(row_bytes * r.cinfo.output_height);
    ok = jpeg_rows(r, pixels.data(), row_bytes);
  }
  const int width = int(r.cinfo.output_width), height = int(r.cinfo.output_height);
  if (r.created) jpeg_destroy_decompress(&r.cinfo);
  if (ok && r.error.truncated) {
    error = path + ": the " + std::string(what) + " is truncated (its data ends before its last row)";
    return false;
  }
  if (!ok) {
    if (error.empty() || r.error.message[0])
      error = path + ": cannot read the " + std::string(what) + " (" + r.error.message + ")";
    return false;
  }
  out = DecodedImage{width, height, false, std::move(pixels)};
  return true;
}

// ---- binary PGM / PPM (P5 / P6) ------------------------------------------------------------

/// The next header number of a PNM file (after whitespace and '#' comments), at most 9 digits.
inline bool pnm_number(const unsigned char* data, std::size_t size, std::size_t& i, std::size_t& value) {
  for (;;) {
    while (i < size && std::isspace(data[i])) ++i;
    if (i < size && data[i] == '#') {
      while (i < size && data[i] != '\n' && data[i] != '\r') ++i;
      continue;
    }
    break;
  }
  std::size_t digits = 0;
  for (value = 0; i < size && std::isdigit(data[i]) && digits < 10; ++i, ++digits) value = value * 10 + (data[i] - '0');
  return digits >= 1 && digits <= 9;
}

inline bool decode_pnm(const unsigned char* data, std::size_t size, const std::string& path, const char* what, ImageForm form,
                       DecodedImage& out, std::string& error) {
  const int channels = data[1] == '6' ? 3 : 1;
  std::size_t i = 2, w = 0, h = 0, maxval = 0;
  if (!pnm_number(data, size, i, w) || !pnm_number(data, size, i, h) || !pnm_number(data, size, i, maxval) || i >= size ||
      !std::isspace(data[i]) || maxval < 1 || maxval > 65535) {
    error = path + ": the " + std::string(what) + " has a bad PGM/PPM header (width, height, maximum value 1 to 65535)";
    return false;
  }
  ++i;  // the single whitespace before the samples
  if (!size_ok(w, h, path, what, error)) return false;
  const std::size_t n = w * h, sample = maxval > 255 ? 2 : 1;
  if (size - i < n * std::size_t(channels) * sample) {
    error = path + ": the " + std::string(what) + " is truncated (" + std::to_string(w) + " x " + std::to_string(h) +
            " pixels need " + std::to_string(n * std::size_t(channels) * sample) + " bytes, the file holds " +
            std::to_string(size - i) + ")";
    return false;
  }
  if (form == ImageForm::Depth && channels != 1) {
    error = path + ": the " + std::string(what) + " must have one channel (a PGM), not three";
    return false;
  }
  const unsigned char* p = data + i;
  const auto at = [&](std::size_t k) -> unsigned { return sample == 2 ? unsigned(p[2 * k]) << 8 | p[2 * k + 1] : p[k]; };
  DecodedImage image{int(w), int(h), form == ImageForm::Depth && sample == 2, {}};
  if (form == ImageForm::Depth) {
    image.bytes.resize(n * sample);
    for (std::size_t k = 0; k < n; ++k) {
      if (sample == 2) {
        const std::uint16_t v = static_cast<std::uint16_t>(at(k));  // big-endian in the file
        std::memcpy(&image.bytes[2 * k], &v, 2);
      } else {
        image.bytes[k] = p[k];
      }
    }
  } else {
    const std::size_t shift = sample == 2 ? 8 : 0, out_channels = form == ImageForm::Rgb8 ? 3 : 1;
    image.bytes.resize(n * out_channels);
    for (std::size_t k = 0; k < n; ++k) {
      const unsigned r = at(channels * k) >> shift, g = at(channels * k + (channels - 1) / 2) >> shift,
                     b = at(channels * k + channels - 1) >> shift;
      if (out_channels == 1)
        image.bytes[k] = channels == 1 ? static_cast<unsigned char>(r) : luma(r, g, b);
      else
        for (std::size_t c = 0; c < 3; ++c) image.bytes[3 * k + c] = static_cast<unsigned char>(c == 0 ? r : c == 1 ? g : b);
    }
  }
  out = std::move(image);
  return true;
}

}  // namespace detail

/// Decodes an encoded image in memory into `form`; `path` and `what` ("frame", "depth image",
/// "colour image") name it in errors. PNG, JPEG (not as depth) or binary PGM/PPM only.
inline bool decode_image(const unsigned char* data, std::size_t size, const std::string& path, const char* what, ImageForm form,
                         DecodedImage& out, std::string& error) {
  error.clear();
  const auto starts = [&](const char* magic, std::size_t n) { return size >= n && std::memcmp(data, magic, n) == 0; };
  if (size == 0) {
    error = path + ": the " + std::string(what) + " is an empty file";
    return false;
  }
  if (size > kMaxImageBytes) {
    error = path + ": the " + std::string(what) + " is larger than " + size_text(kMaxImageBytes);
    return false;
  }
  if (starts("\x89PNG\r\n\x1a\n", 8)) return detail::decode_png(data, size, path, what, form, out, error);
  if (starts("\xFF\xD8", 2)) return detail::decode_jpeg(data, size, path, what, form, out, error);
  if (starts("P5", 2) || starts("P6", 2)) return detail::decode_pnm(data, size, path, what, form, out, error);
  error = path + ": the " + std::string(what) + " is not a PNG, JPEG or binary PGM/PPM file";
  return false;
}

}  // namespace posekit_examples
