# Compile flags of our own targets: warnings (-Wall -Wextra, kept at zero), floating-point code
# generation, and the sanitizer switch of the debug preset. Third-party headers come in as SYSTEM
# includes so their warnings are not ours.
#
# -fno-math-errno and -fno-trapping-math change no result: no run unmasks floating-point traps or
# reads errno after sqrt. They let GCC if-convert a select between two computed values and inline
# sqrt without its errno branch, without which the fluid kernels' k loops do not vectorise
# (docs/benchmarks.md, "Fluid against OpenFOAM").

add_library(barchan_compile_flags INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(barchan_compile_flags INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wno-unknown-pragmas>
    $<$<COMPILE_LANGUAGE:CXX>:-fno-math-errno -fno-trapping-math>)
endif()
if(BARCHAN_KOKKOS_CUDA_LANGUAGE)
  target_compile_options(barchan_compile_flags INTERFACE
    $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wextra>)
endif()
if(BARCHAN_WARNINGS_AS_ERRORS)
  target_compile_options(barchan_compile_flags INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

if(BARCHAN_SANITIZE)
  target_compile_options(barchan_compile_flags INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined>)
  target_link_options(barchan_compile_flags INTERFACE -fsanitize=address,undefined)
endif()
