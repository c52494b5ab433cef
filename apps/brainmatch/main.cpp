#include <malloc.h>

#include <string>
#include <vector>

#include "commands.h"

int main(int argc, char** argv) {
  // Keep freed memory in the process: the pipeline allocates and frees many large buffers,
  // and on virtual machines every fresh page costs a slow fault (measured: marching cubes
  // 0.12 s with fresh pages against 0.03 s with reused ones on Colin27).
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
  std::vector<std::string> args(argv + 1, argv + argc);
  return brainmatch::app::run(args);
}
