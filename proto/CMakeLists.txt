# floc_proto: the floc.v1 messages and gRPC services (C++ namespace floc::v1).
# Generated with explicit protoc + grpc_cpp_plugin calls (Debian's protobuf
# ships no CMake config; see docs/service.md).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

set(FLOC_PROTO_FILES
  floc/v1/types.proto
  floc/v1/options.proto
  floc/v1/floorplan_admin.proto
  floc/v1/localization.proto
  floc/v1/resume.proto)
set(FLOC_PROTO_SERVICES floc/v1/floorplan_admin.proto floc/v1/localization.proto)
set(FLOC_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${FLOC_PROTO_OUT})

set(_srcs)
foreach(_proto IN LISTS FLOC_PROTO_FILES)
  get_filename_component(_dir ${_proto} DIRECTORY)
  get_filename_component(_name ${_proto} NAME_WE)
  set(_base ${FLOC_PROTO_OUT}/${_dir}/${_name})
  set(_outs ${_base}.pb.cc ${_base}.pb.h)
  set(_args --cpp_out=${FLOC_PROTO_OUT})
  if(_proto IN_LIST FLOC_PROTO_SERVICES)
    list(APPEND _outs ${_base}.grpc.pb.cc ${_base}.grpc.pb.h ${_base}_mock.grpc.pb.h)
    list(APPEND _args --grpc_out=generate_mock_code=true:${FLOC_PROTO_OUT}
         --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>)
  endif()
  add_custom_command(
    OUTPUT ${_outs}
    COMMAND protobuf::protoc ARGS -I ${CMAKE_CURRENT_SOURCE_DIR} ${_args} ${_proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${_proto} ${FLOC_PROTO_FILES} protobuf::protoc gRPC::grpc_cpp_plugin
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${_proto}"
    VERBATIM)
  list(APPEND _srcs ${_base}.pb.cc)
  if(_proto IN_LIST FLOC_PROTO_SERVICES)
    list(APPEND _srcs ${_base}.grpc.pb.cc)
  endif()
endforeach()

# grpc.health.v1 (from Debian's grpc-proto) for clients: `floc health` and the tests.
find_file(FLOC_HEALTH_PROTO grpc/health/v1/health.proto PATHS /usr/share/grpc-proto REQUIRED NO_DEFAULT_PATH)
get_filename_component(_health_root ${FLOC_HEALTH_PROTO} DIRECTORY)
get_filename_component(_health_root ${_health_root}/../../.. ABSOLUTE)
set(_hbase ${FLOC_PROTO_OUT}/grpc/health/v1/health)
add_custom_command(
  OUTPUT ${_hbase}.pb.cc ${_hbase}.pb.h ${_hbase}.grpc.pb.cc ${_hbase}.grpc.pb.h
  COMMAND protobuf::protoc ARGS -I ${_health_root} --cpp_out=${FLOC_PROTO_OUT}
          --grpc_out=${FLOC_PROTO_OUT} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          grpc/health/v1/health.proto
  DEPENDS ${FLOC_HEALTH_PROTO} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc grpc/health/v1/health.proto"
  VERBATIM)
list(APPEND _srcs ${_hbase}.pb.cc ${_hbase}.grpc.pb.cc)
set(FLOC_HEALTH_PROTO_ROOT ${_health_root} CACHE INTERNAL "")

add_library(floc_proto ${_srcs})
target_include_directories(floc_proto PUBLIC ${FLOC_PROTO_OUT})
target_link_libraries(floc_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not held to floc's warning flags.

# Where the .proto sources live (for the Python client test's stub generation).
set(FLOC_PROTO_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")
