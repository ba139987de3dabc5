// tinyobjloader compiled into the fuzz targets from Debian's header, with the targets'
// instrumentation, so libFuzzer sees (and ASan/UBSan check) the OBJ parser's own code rather
// than the uninstrumented shared library the examples link.
#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>
