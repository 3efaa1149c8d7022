vobj_add_test(test_core
  SOURCES test_affine.cpp test_volume.cpp test_error.cpp test_parallel.cpp test_huge_buffer.cpp test_atomic_file.cpp
  LIBS vobj::core)
