# tests/common/: the shared layer (npy, file I/O, the JSON reader, ParallelFor, the skeleton).
bailando_add_test(NAME common_test
  SOURCES npy_test.cc npy_stream_writer_test.cc file_io_test.cc json_reader_test.cc parallel_for_test.cc
          smpl_skeleton_test.cc exit_codes_test.cc
  LIBS bailando_common)
