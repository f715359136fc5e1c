format: clamber.environment/1
friction: 0.5
goal:
  position: [1.2, 0, 0]
  radius: 0.2
name: walk_flat_mesh_wall
start:
  left_foot:
    position: [0, 0.1, 0]
    quaternion: [0, 0, 0, 1]
  right_foot:
    position: [0, -0.1, 0]
    quaternion: [0, 0, 0, 1]
surfaces:
- kind: ground
  vertices:
  - [-0.5, -1, 0]
  - [3, -1, 0]
  - [3, 1, 0]
  - [-0.5, 1, 0]
obstacles:
- mesh:
    vertices:
    - [0.45, -1.0, 0.0]
    - [0.45, -1.0, 1.0]
    - [0.45, 0.3, 0.0]
    - [0.45, 0.3, 1.0]
    - [0.75, -1.0, 0.0]
    - [0.75, -1.0, 1.0]
    - [0.75, 0.3, 0.0]
    - [0.75, 0.3, 1.0]
    triangles:
    - [1, 3, 0]
    - [4, 1, 0]
    - [0, 3, 2]
    - [2, 4, 0]
    - [1, 7, 3]
    - [5, 1, 4]
    - [5, 7, 1]
    - [3, 7, 2]
    - [6, 4, 2]
    - [2, 7, 6]
    - [6, 5, 4]
    - [7, 5, 6]
