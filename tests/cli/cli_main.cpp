// Catch2 main of the command-line tests. These run the built executables as a user would, so this
// binary initialises neither MPI nor Kokkos itself.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
