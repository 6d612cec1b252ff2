# floc_client_lib (stubs with deadlines, dataset -> frames, trajectory PNG)
# and the `floc` CLI.
find_package(gRPC CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_library(floc_client_lib floc_client.cc dataset_frames.cc trajectory_png.cc floorplan_import.cc)
target_include_directories(floc_client_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_client_lib
  PUBLIC floc_proto floc_core floc_sim gRPC::grpc++ absl::strings CLI11::CLI11
  PRIVATE opencv_imgproc opencv_imgcodecs)
floc_target_options(floc_client_lib)

add_executable(floc main.cc)
target_link_libraries(floc PRIVATE floc_client_lib floc_eval_cli CLI11::CLI11)
floc_target_options(floc)
