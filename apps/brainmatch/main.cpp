#include <string>
#include <vector>

#include "brainmatch/core/malloc_tuning.h"
#include "commands.h"

namespace {

// Before the shared libraries' initializers (GDCM's dictionaries, ITK's factories): the run
// again with the malloc tunables (malloc_tuning.h) then costs the first run little.
void before_initializers(int, char** argv, char** envp) { brainmatch::exec_with_malloc_tunables(argv, envp); }
__attribute__((section(".preinit_array"), used)) void (*const preinit)(int, char**,
                                                                       char**) = before_initializers;

}  // namespace

int main(int argc, char** argv) {
  // The pipeline allocates and frees many large buffers, and on virtual machines every fresh
  // page costs a slow fault (marching cubes 0.12 s with fresh pages against 0.03 s with reused
  // ones on Colin27): freed memory is kept, and backed by huge pages (malloc_tuning.h).
  brainmatch::tune_malloc();
  std::vector<std::string> args(argv + 1, argv + argc);
  return brainmatch::app::run(args);
}
