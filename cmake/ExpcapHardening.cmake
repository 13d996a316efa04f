# Hardening configurations (issue 12); each is its own build folder, never mixed with the default
# Release build:
#  - EXPCAP_SANITIZE=ON (gcc or clang): everything built with AddressSanitizer +
#    UndefinedBehaviorSanitizer (a finding aborts: -fno-sanitize-recover) and libstdc++'s
#    _GLIBCXX_ASSERTIONS (bounds-checked operator[], front(), back() ...). Optimised at -O1 without
#    debug info (-g0): compiling and linking cost much less, and ASan's reports still name the
#    functions (symbolised from the symbol table). scripts/sanitize.sh builds and runs it.
#  - EXPCAP_BUILD_FUZZ=ON (clang only): the libFuzzer targets in fuzz/, with the readers they link
#    built with -fsanitize=fuzzer-no-link,address,undefined. scripts/fuzz.sh builds and runs them.
option(EXPCAP_SANITIZE "Build everything with ASan + UBSan + _GLIBCXX_ASSERTIONS" OFF)
option(EXPCAP_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)

if(EXPCAP_SANITIZE AND EXPCAP_BUILD_FUZZ)
  message(FATAL_ERROR "EXPCAP_SANITIZE and EXPCAP_BUILD_FUZZ are separate configurations")
endif()

set(_expcap_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
# Eigen's heap allocator must be the same in every object of a program. Under ASan
# (__SANITIZE_ADDRESS__) Eigen 3.4 stops trusting glibc's 16-byte-aligned malloc and switches to its
# "handmade" allocator, which keeps the original pointer in front of each block; Debian's libceres.a
# is not instrumented and carries out-of-line copies of the same inline functions using plain
# malloc. The linker keeps one copy of each, so a block allocated by one and freed by the other
# (a heap-buffer-overflow in BuildEigenspace, caricature tests, found by this stage). Pinning
# EIGEN_MALLOC_ALREADY_ALIGNED=1 gives every object the plain-malloc path, which is correct on
# x86-64 glibc (malloc aligns to 16 bytes = EIGEN_DEFAULT_ALIGN_BYTES without AVX flags).
set(_expcap_eigen_alloc -DEIGEN_MALLOC_ALREADY_ALIGNED=1)

if(EXPCAP_SANITIZE)
  # Replaces the build type's optimisation flags (add_compile_options comes after them, and the
  # last -O wins); assertions stay on (no NDEBUG), Eigen's index checks included.
  add_compile_options(${_expcap_sanitizers} -O1 -g0 -U NDEBUG -D_GLIBCXX_ASSERTIONS ${_expcap_eigen_alloc})
  add_link_options(${_expcap_sanitizers})
endif()

if(EXPCAP_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EXPCAP_BUILD_FUZZ needs clang (libFuzzer): configure with "
                        "CC=clang CXX=clang++ in a build folder of its own (scripts/fuzz.sh)")
  endif()
  add_compile_options(${_expcap_sanitizers} -fsanitize=fuzzer-no-link -O1 -gline-tables-only -U NDEBUG
                      -D_GLIBCXX_ASSERTIONS ${_expcap_eigen_alloc})
  add_link_options(${_expcap_sanitizers})
endif()
