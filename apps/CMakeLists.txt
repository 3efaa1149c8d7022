# The vobj command. Each sub-command lives in cmd_<name>.cpp and registers itself (command.h), each
# benchmark of `vobj bench` in bench_<name>.cpp (bench.h); one whose library is not built is left out.
set(VOBJ_CMD_SOURCES main.cpp command.cpp frame_share.cpp)
file(GLOB VOBJ_CMD_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(vobj ${VOBJ_CMD_SOURCES} ${VOBJ_CMD_FILES})
target_link_libraries(vobj PRIVATE vobj::core CLI11::CLI11 nlohmann_json::nlohmann_json vobj::warnings)
foreach(lib io registration render scene_io bench_scenarios)
  if(TARGET vobj::${lib})
    target_link_libraries(vobj PRIVATE vobj::${lib})
    string(TOUPPER ${lib} LIBU)
    target_compile_definitions(vobj PRIVATE VOBJ_HAVE_${LIBU}=1)
  endif()
endforeach()
set_target_properties(vobj PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# vobj bench accuracy: where it caches ground-truth images and finds its plotting script.
set_source_files_properties(bench_accuracy.cpp PROPERTIES COMPILE_DEFINITIONS
  "VOBJ_ACCURACY_CACHE_DIR=\"${PROJECT_BINARY_DIR}/out/ground-truth\";VOBJ_ACCURACY_PLOT_SCRIPT=\"${PROJECT_SOURCE_DIR}/scripts/plot-accuracy\"")
# vobj bench vtk: the driver that runs VTK's peer and grabs its image.
set_source_files_properties(bench_vtk.cpp PROPERTIES COMPILE_DEFINITIONS
  "VOBJ_VTK_PEER_SCRIPT=\"${PROJECT_SOURCE_DIR}/scripts/vtk-peer-image\"")
# Open MPI (optional): `mpirun -np N vobj animate ...` shares the frames among N processes
# (frame_share.h). Without it vobj is built as before and refuses to run under mpirun.
option(VOBJ_MPI "Build vobj animate with MPI when an MPI library is found" ON)
if(VOBJ_MPI)
  find_package(MPI COMPONENTS C QUIET)
endif()
if(MPI_C_FOUND)
  target_link_libraries(vobj PRIVATE MPI::MPI_C)
  target_compile_definitions(vobj PRIVATE VOBJ_HAVE_MPI=1)
  message(STATUS "vobj animate: MPI ${MPI_C_VERSION} (${MPI_C_LIB_NAMES})")
else()
  message(STATUS "vobj animate: no MPI (install libopenmpi-dev for mpirun -np N vobj animate)")
endif()
