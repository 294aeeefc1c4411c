# One library per layer; each depends only on the layers below it:
# util -> mesh -> spectral -> descriptors -> bof -> fsg -> retrieval -> store, index -> collection;
# correspondence (dense maps) sits on fsg and retrieval's data sets, beside store and index.

add_library(shape_util util/error.cpp util/file.cpp util/cancel.cpp util/allocator.cpp
            util/huge_pages.cpp)
target_include_directories(shape_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
shape_warnings(shape_util)

add_library(shape_mesh
  mesh/mesh.cpp
  mesh/read_mesh.cpp
  mesh/repair_mesh.cpp
  mesh/decimate_mesh.cpp
  mesh/mesh_topology.cpp
  mesh/prepare_mesh.cpp
  mesh/primitives.cpp
  mesh/write_mesh.cpp
  mesh/geodesic_distance.cpp)
target_link_libraries(shape_mesh PUBLIC shape_util Eigen3::Eigen
                      PRIVATE OpenMeshCore OpenMeshTools OpenMP::OpenMP_CXX)
shape_warnings(shape_mesh)
# OpenMesh (decimation only: the reader is the project's own) warns under -Wall with g++ 12;
# its headers are private to one file here.
set_source_files_properties(mesh/decimate_mesh.cpp PROPERTIES
  COMPILE_OPTIONS "-Wno-maybe-uninitialized;-Wno-pedantic;-Wno-unused-parameter")

add_library(shape_spectral
  spectral/laplacian.cpp
  spectral/block_lanczos.cpp
  spectral/eigenbasis.cpp)
target_link_libraries(shape_spectral PUBLIC shape_mesh PRIVATE Spectra::Spectra OpenMP::OpenMP_CXX)
shape_warnings(shape_spectral)

add_library(shape_descriptors
  descriptors/spectral_signature.cpp
  descriptors/hks.cpp
  descriptors/wks.cpp
  descriptors/sihks.cpp
  descriptors/sgws.cpp
  descriptors/descriptor.cpp
  descriptors/geodesic_spectrum.cpp)
target_link_libraries(shape_descriptors PUBLIC shape_spectral PRIVATE OpenMP::OpenMP_CXX)
shape_warnings(shape_descriptors)

add_library(shape_bof
  bof/kmeans.cpp
  bof/vocabulary.cpp
  bof/pyramid.cpp
  bof/fused_pyramid.cpp
  bof/spectrum_channel.cpp)
target_link_libraries(shape_bof PUBLIC shape_util Eigen3::Eigen PRIVATE shape_spectral OpenMP::OpenMP_CXX)
shape_warnings(shape_bof)

# The feature structural graph descriptor and its uses (Xia & Hao).
add_library(shape_fsg fsg/fsg_descriptor.cpp fsg/fsg_apps.cpp)
target_link_libraries(shape_fsg PUBLIC shape_descriptors shape_bof PRIVATE OpenMP::OpenMP_CXX)
shape_warnings(shape_fsg)

add_library(shape_retrieval
  retrieval/measures.cpp
  retrieval/dataset.cpp
  retrieval/spectrum_cache.cpp
  retrieval/options.cpp
  retrieval/features.cpp
  retrieval/training.cpp
  retrieval/query_expansion.cpp
  retrieval/diffusion.cpp
  retrieval/local_scale.cpp
  retrieval/evaluate_dataset.cpp)
target_link_libraries(shape_retrieval PUBLIC shape_descriptors shape_bof shape_fsg PRIVATE OpenMP::OpenMP_CXX)
shape_warnings(shape_retrieval)

# Dense correspondence: functional maps with the orientation term, ZoomOut, point maps, and
# their evaluation against ground truth.
add_library(shape_correspondence
  correspondence/nearest_rows.cpp
  correspondence/orientation_operator.cpp
  correspondence/functional_map.cpp
  correspondence/point_map.cpp
  correspondence/zoomout.cpp
  correspondence/dense_map.cpp
  correspondence/shape_map.cpp
  correspondence/map_evaluation.cpp
  correspondence/evaluate_correspondence.cpp)
target_link_libraries(shape_correspondence PUBLIC shape_fsg shape_retrieval
                      PRIVATE OpenMP::OpenMP_CXX)
shape_warnings(shape_correspondence)

# Store and index: SQLite and FLANN each behind one header, in one .cpp.

add_library(shape_store store/store.cpp)
target_link_libraries(shape_store PUBLIC shape_retrieval PRIVATE SQLite::SQLite3)
shape_warnings(shape_store)

add_library(shape_index index/index.cpp index/flann_index.cpp index/spectrum_probe.cpp
            index/row_store.cpp)
target_link_libraries(shape_index PUBLIC shape_bof PRIVATE flann::flann_cpp)
shape_warnings(shape_index)
# FLANN's headers trip -Wall/-Wpedantic under g++ 12; they are private to one file.
set_source_files_properties(index/flann_index.cpp PROPERTIES
  COMPILE_OPTIONS "-Wno-pedantic;-Wno-unused-parameter;-Wno-unused-variable;-Wno-sign-compare;-Wno-deprecated-declarations;-Wno-unused-but-set-variable;-Wno-maybe-uninitialized;-Wno-nonnull")

# The service's domain logic (no gRPC): collection = store + index + retrieval.
add_library(shape_collection collection/collection.cpp)
target_link_libraries(shape_collection PUBLIC shape_retrieval shape_store shape_index
                      PRIVATE OpenMP::OpenMP_CXX)
shape_warnings(shape_collection)
