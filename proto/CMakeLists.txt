# proto/: the bailando.v1 gRPC API (bailando_proto), plus the standard grpc.health.v1 messages so
# that clients (the health probe) can call the server's health service. (libgrpc++ implements the
# health service with upb, so these C++ messages do not clash with it.)
set(BAILANDO_GRPC_PROTO_DIR "/usr/share/grpc-proto" CACHE PATH "Directory holding grpc/health/v1/health.proto")

# bailando_grpc_proto(<import dir> <path relative to it>): protoc + grpc_cpp_plugin into the build
# tree, keeping the relative path, so generated headers are included as "<path>.grpc.pb.h".
set(_generated_sources)
function(bailando_grpc_proto import_dir rel_path)
  string(REGEX REPLACE "\\.proto$" "" stem ${rel_path})
  set(out ${CMAKE_CURRENT_BINARY_DIR})
  set(outputs ${out}/${stem}.pb.cc ${out}/${stem}.pb.h ${out}/${stem}.grpc.pb.cc ${out}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND protobuf::protoc
      --cpp_out=${out} --grpc_out=${out}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      -I ${import_dir} ${import_dir}/${rel_path}
    DEPENDS ${import_dir}/${rel_path} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${rel_path}"
    VERBATIM)
  set(_generated_sources ${_generated_sources} ${outputs} PARENT_SCOPE)
endfunction()

bailando_grpc_proto(${CMAKE_CURRENT_SOURCE_DIR} bailando/v1/dance.proto)
# The error details of INVALID_ARGUMENT (google.rpc.Status holding a google.rpc.BadRequest),
# declared as googleapis publishes them (Debian has no googleapis protos).
bailando_grpc_proto(${CMAKE_CURRENT_SOURCE_DIR} google/rpc/status.proto)
bailando_grpc_proto(${CMAKE_CURRENT_SOURCE_DIR} google/rpc/error_details.proto)
bailando_grpc_proto(${BAILANDO_GRPC_PROTO_DIR} grpc/health/v1/health.proto)

# bad_request.cc: the one hand-written file here, the BadRequest details both sides share.
add_library(bailando_proto ${_generated_sources} bad_request.cc)
target_link_libraries(bailando_proto PUBLIC protobuf::libprotobuf gRPC::grpc++ absl::status
                      absl::cord)
target_include_directories(bailando_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
