// cast-mesh-import: the child process of an isolated mesh import (mesh_import.hpp,
// ImportIsolation). Run by cast-server, not by hand.

#include "cast/geometry/mesh_import.hpp"

int main(int argc, char** argv) {
  return cast::geometry::runMeshImportChild(argc, argv);
}
