// stb_image and tinyobjloader compiled into the fuzz targets from Debian's headers, with the
// targets' instrumentation, so libFuzzer sees (and ASan/UBSan check) the decoders' own code
// rather than the uninstrumented shared libraries the examples link.
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>
