bailando_add_test(NAME npy_test SOURCES npy_test.cc LIBS bailando_common)
