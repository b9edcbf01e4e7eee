# Warning flags for our own targets (-Wall -Wextra, kept at zero) and the sanitizer switch of the
# debug preset. Third-party headers come in as SYSTEM includes so their warnings are not ours.

add_library(barchan_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(barchan_warnings INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wno-unknown-pragmas>)
endif()
if(BARCHAN_KOKKOS_CUDA_LANGUAGE)
  target_compile_options(barchan_warnings INTERFACE
    $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wextra>)
endif()
if(BARCHAN_WARNINGS_AS_ERRORS)
  target_compile_options(barchan_warnings INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

if(BARCHAN_SANITIZE)
  target_compile_options(barchan_warnings INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined>)
  target_link_options(barchan_warnings INTERFACE -fsanitize=address,undefined)
endif()
