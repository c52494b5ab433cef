// Force-included by clang builds only (the sanitizer and fuzzing builds, CMakeLists.txt):
// Debian's ITK 5.2 generated itk_compiler_detection.h for GNU alone and stops with
// "Unsupported compiler" under clang. Its macros are C++98 compatibility shims that a C++17
// compiler answers either way, so it is read once as GCC 12 (what Debian built ITK with) and
// clang's own __clang__ and __GNUC__ 4.2 are restored at once.
#if defined(__clang__) && __has_include(<itk_compiler_detection.h>)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wbuiltin-macro-redefined"
#undef __clang__
#undef __GNUC__
#undef __GNUC_MINOR__
#define __GNUC__ 12
#define __GNUC_MINOR__ 2
#include <itk_compiler_detection.h>
#undef __GNUC__
#undef __GNUC_MINOR__
#define __GNUC__ 4
#define __GNUC_MINOR__ 2
#define __clang__ 1
#pragma clang diagnostic pop
#endif
