"""Python client for cast-server, the CAST planning server (HTTP/JSON API v1).

Standard library only (urllib, json, base64), Python 3.8+: it runs in Rhino 8's Python 3 script
component, in Grasshopper and in plain COMPAS scripts. The contract is API.md; every method maps
to one route and returns the decoded JSON body.

    from cast_client import CastClient, CastError, joint_trajectory

    client = CastClient("http://127.0.0.1:8080")          # token: argument or $CAST_TOKEN
    scene = client.create_scene("bar_lab", [{"id": "box", "mesh": box}])  # COMPAS Box/Mesh
    result = client.plan(scene["id"], start=[...18 values], goal={"robot1": frame})
    trajectory = joint_trajectory(result)                  # compas_fab JointTrajectory

Errors: every non-2xx answer raises CastError with the fields of the server's error body
(`status`, `code`, `name`, `message`, `path`, `source`, `retry_after`); a failed plan (422) also
carries `plan_id`. A server that cannot be reached raises CastConnectionError (a CastError with
`status` None and `name` "CONNECTION_ERROR").

COMPAS objects (compas 2.x: `__dtype__` and `__data__`; compas 1.x: `dtype` and `to_data()`) are
turned into `{"dtype", "data"}` envelopes wherever a request takes geometry or configurations;
plain dicts pass through unchanged. Mesh files are sent with mesh_from_file().
"""

import base64
import http.client
import json
import math
import os
import socket
import time
import urllib.error
import urllib.parse
import urllib.request

__all__ = [
    "CastClient",
    "CastError",
    "CastConnectionError",
    "to_data",
    "mesh_from_file",
    "scene_object",
    "configuration",
    "parse_sse",
    "joint_trajectory",
    "rrc_instructions",
    "rrc_send",
    "TERMINAL_STATES",
]

__version__ = "0.1.0"

DEFAULT_URL = "http://127.0.0.1:8080"
DEFAULT_TIMEOUT_S = 120.0
MESH_FORMATS = ("stl", "obj", "ply", "gltf", "glb", "dae")
# "compas_fab1" is the old name of "compas_fab_0.28" (the server accepts both).
TRAJECTORY_FORMATS = ("compas_fab", "compas_fab_0.28", "compas_fab1", "rrc", "csv")
# A job in one of these states changes no more.
TERMINAL_STATES = ("succeeded", "failed", "cancelled")


# ----------------------------------------------------------------------------------------------
# Errors


class CastError(Exception):
    """An error answer of cast-server (non-2xx), or a failure to talk to it.

    Attributes
    ----------
    status : int or None
        The HTTP status (None when no answer arrived).
    code : int or None
        API.md's numeric code (MoveIt's MoveItErrorCodes where one exists, e.g. -12).
    name : str or None
        The code's name, e.g. "GOAL_IN_COLLISION", "INVALID_REQUEST", "NOT_FOUND".
    message : str
        What went wrong, in words.
    path : str or None
        The JSON pointer of the offending request field (request-shape errors).
    source : str or None
        "request", "planner" or "server".
    retry_after : float or None
        Seconds to wait before retrying (429 OVERLOADED), from the Retry-After header.
    plan_id : str or None
        The id of the stored failed plan (422 from POST /v1/plans).
    body : dict or None
        The whole decoded error body.
    method, url : str or None
        The request that failed.
    """

    def __init__(self, message, status=None, code=None, name=None, path=None, source=None,
                 retry_after=None, plan_id=None, body=None, method=None, url=None):
        super(CastError, self).__init__(message)
        self.message = message
        self.status = status
        self.code = code
        self.name = name
        self.path = path
        self.source = source
        self.retry_after = retry_after
        self.plan_id = plan_id
        self.body = body
        self.method = method
        self.url = url

    def __str__(self):
        head = []
        if self.status is not None:
            head.append(str(self.status))
        if self.name:
            head.append(self.name if self.code is None else "%s (%s)" % (self.name, self.code))
        text = " ".join(head)
        if self.path:
            text += " at " + self.path
        text = (text + ": " if text else "") + str(self.message)
        if self.plan_id:
            text += " [plan %s]" % self.plan_id
        if self.method and self.url:
            text += " [%s %s]" % (self.method, self.url)
        return text

    @classmethod
    def from_response(cls, status, payload, headers=None, method=None, url=None):
        """Builds the error from an HTTP answer: status, raw body bytes and headers."""
        body = None
        try:
            body = json.loads(payload.decode("utf-8")) if payload else None
        except (ValueError, UnicodeDecodeError):
            body = None
        error = body.get("error") if isinstance(body, dict) else None
        retry_after = _retry_after(headers)
        if not isinstance(error, dict):
            text = payload.decode("utf-8", "replace").strip() if payload else ""
            return cls(text or "HTTP %d" % status, status=status, retry_after=retry_after,
                       body=body, method=method, url=url)
        plan_id = body.get("id") if isinstance(body.get("id"), str) else None
        return cls(error.get("message", ""), status=status, code=error.get("code"),
                   name=error.get("name"), path=error.get("path"), source=error.get("source"),
                   retry_after=retry_after, plan_id=plan_id, body=body, method=method, url=url)


class CastConnectionError(CastError):
    """cast-server could not be reached, or the connection failed or timed out mid-answer."""

    def __init__(self, message, method=None, url=None):
        super(CastConnectionError, self).__init__(message, name="CONNECTION_ERROR",
                                                  method=method, url=url)


def _retry_after(headers):
    value = headers.get("Retry-After") if headers is not None else None
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        return None


# ----------------------------------------------------------------------------------------------
# Conversions: COMPAS objects, mesh files, configurations


def _is_compas(value):
    """True for a COMPAS object (2.x: __dtype__/__data__; 1.x: a dtype string)."""
    if isinstance(value, type):
        return False
    return (hasattr(value, "__data__") and hasattr(value, "__dtype__")) or \
        isinstance(getattr(value, "dtype", None), str)


def _compas_envelope(value):
    """The {"dtype", "data"} envelope of a COMPAS object, or None when it is not one."""
    if isinstance(value, type):
        return None
    dtype = data = None
    if hasattr(value, "__data__") and hasattr(value, "__dtype__"):  # compas 2.x
        dtype, data = value.__dtype__, value.__data__
    elif hasattr(value, "dtype") and hasattr(value, "to_data"):  # compas 1.x
        dtype, data = value.dtype, value.to_data()
    elif hasattr(value, "dtype") and hasattr(value, "data"):
        dtype, data = value.dtype, value.data
    if not isinstance(dtype, str) or not isinstance(data, dict):
        return None  # e.g. a numpy array: its dtype is no COMPAS dtype
    return {"dtype": dtype, "data": to_data(data)}


def to_data(value):
    """Turns a value into plain JSON data, COMPAS objects into {"dtype", "data"} envelopes.

    Dicts, lists and tuples are walked (their COMPAS members converted); strings, numbers, bools
    and None pass through; objects with `tolist()` (numpy arrays) become lists.

    Raises
    ------
    TypeError
        For a value that is none of these.
    """
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    if isinstance(value, dict):
        return dict((str(k), to_data(v)) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return [to_data(v) for v in value]
    envelope = _compas_envelope(value)
    if envelope is not None:
        return envelope
    if hasattr(value, "tolist"):
        return to_data(value.tolist())
    try:  # other iterables of numbers (compas 1.x Vector, Rhino Point3d, ...)
        return [to_data(v) for v in value]
    except TypeError:
        pass
    raise TypeError("cannot send a %s to cast-server: expected a COMPAS object, a dict, a list "
                    "or a number" % type(value).__name__)


def mesh_from_file(path, format=None):
    """Reads a mesh file into API.md's embedded-file mesh.

    Parameters
    ----------
    path : str
        A .stl, .obj, .ply, .gltf, .glb or .dae (COLLADA) file (a .gltf must embed its buffers).
    format : str, optional
        Overrides the format taken from the file's extension.

    Returns
    -------
    dict
        {"format": "stl", "data_base64": "..."}

    Raises
    ------
    ValueError
        For an unsupported format. OSError when the file cannot be read.
    """
    path = os.fspath(path)
    fmt = (format or os.path.splitext(path)[1].lstrip(".")).lower()
    if fmt not in MESH_FORMATS:
        raise ValueError("%s: expected a mesh file with one of the extensions %s, got %r"
                         % (path, ", ".join(MESH_FORMATS), fmt))
    with open(path, "rb") as f:
        data = f.read()
    return {"format": fmt, "data_base64": base64.b64encode(data).decode("ascii")}


def _is_mesh_path(value):
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    return isinstance(value, str) and \
        os.path.splitext(value)[1].lstrip(".").lower() in MESH_FORMATS


def _mesh(value):
    if _is_mesh_path(value):
        return mesh_from_file(value)
    return to_data(value)


def _urdf_mesh_uris(urdf_xml):
    """The mesh filenames a URDF writes: [(uri, "collision" | "visual", link name)]."""
    import xml.etree.ElementTree as ElementTree
    root = ElementTree.fromstring(urdf_xml)
    found = []
    for link in root.iter("link"):
        for kind in ("collision", "visual"):
            for element in link.iter(kind):
                for mesh in element.iter("mesh"):
                    uri = mesh.get("filename")
                    if uri:
                        found.append((uri, kind, link.get("name")))
    return found


def _resolve_mesh_uri(uri, urdf_dir, package_dirs):
    """The local file of a mesh URI, as compas_robots' loaders and ROS find it: package://NAME/rest
    in package_dirs[NAME], else in a folder NAME next to the URDF or one or two levels up
    (compas_fab's robot library: ROBOT/urdf/x.urdf with ROBOT/NAME/...); file:// and absolute
    paths as they are; relative names against the URDF's folder. None when no file is there."""
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://"):].partition("/")
        roots = []
        if package in package_dirs:
            roots.append(os.fspath(package_dirs[package]))
        else:
            folder = os.path.abspath(urdf_dir)
            for _ in range(3):
                roots.append(os.path.join(folder, package))
                folder = os.path.dirname(folder)
        for root in roots:
            candidate = os.path.join(root, rest)
            if os.path.isfile(candidate):
                return candidate
        return None
    if uri.startswith("file://"):
        candidate = uri[len("file://"):]
    elif os.path.isabs(uri):
        candidate = uri
    else:
        candidate = os.path.join(urdf_dir, uri)
    return candidate if os.path.isfile(candidate) else None


def mesh_digest(value):
    """The SHA-256 the server knows a mesh value by: of its JSON with sorted keys and no spaces
    (as the server writes it back)."""
    import hashlib
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def robot_upload(urdf_path, srdf_path=None, package_dirs=None, robot_id=None, cast=None):
    """The body of POST /v1/robots for a cell's files.

    Reads the URDF (and SRDF) text and every mesh file the URDF names, found as compas_robots
    and ROS find them (see _resolve_mesh_uri; `package_dirs` {NAME: folder} wins). A visual
    mesh that is not there is left out (the server warns and does not draw it); a collision
    mesh that is not there is left out too, and the server refuses the upload naming its link
    and URI.
    """
    urdf_path = os.fspath(urdf_path)
    with open(urdf_path, "r", encoding="utf-8") as f:
        urdf = f.read()
    body = {"urdf": urdf, "meshes": {}}
    if srdf_path is not None:
        with open(os.fspath(srdf_path), "r", encoding="utf-8") as f:
            body["srdf"] = f.read()
    if robot_id is not None:
        body["id"] = robot_id
    if cast is not None:
        body["cast"] = cast
    urdf_dir = os.path.dirname(os.path.abspath(urdf_path))
    for uri, _kind, _link in _urdf_mesh_uris(urdf):
        if uri in body["meshes"]:
            continue
        local = _resolve_mesh_uri(uri, urdf_dir, package_dirs or {})
        if local is not None:
            body["meshes"][uri] = mesh_from_file(local)
    return body


def _merged_mesh_data(meshes):
    """One bare compas.datastructures/Mesh data dict of several COMPAS meshes (a file's parts)."""
    vertex = {}
    face = {}
    for mesh in meshes:
        keys = {}
        for key in mesh.vertices():
            x, y, z = mesh.vertex_coordinates(key)
            keys[key] = len(vertex)
            vertex[str(len(vertex))] = {"x": x, "y": y, "z": z}
        for f in mesh.faces():
            face[str(len(face))] = [keys[v] for v in mesh.face_vertices(f)]
    return {"vertex": vertex, "face": face}


def robot_upload_from_model(model, srdf=None, robot_id=None, cast=None):
    """The body of POST /v1/robots for a compas_robots RobotModel whose geometry is loaded
    (model.load_geometry(...)): its URDF (model.to_urdf_string()) and each mesh it loaded, as
    COMPAS mesh data under the filename the URDF writes. `srdf`: the SRDF's text."""
    urdf = model.to_urdf_string()
    if isinstance(urdf, bytes):  # compas_robots 0.4 gives bytes
        urdf = urdf.decode("utf-8")
    body = {"urdf": urdf, "meshes": {}}
    if srdf is not None:
        body["srdf"] = srdf
    if robot_id is not None:
        body["id"] = robot_id
    if cast is not None:
        body["cast"] = cast
    for link in model.links:
        for element in list(link.collision) + list(link.visual):
            shape = element.geometry.shape
            filename = getattr(shape, "filename", None)
            meshes = getattr(shape, "meshes", None)
            if filename and meshes and filename not in body["meshes"]:
                body["meshes"][filename] = _merged_mesh_data(meshes)
    return body


def scene_object(object_id, mesh, frame=None):
    """One scene object: {"id", "mesh", "frame"?}.

    `mesh` is a COMPAS Mesh or Box, a mesh dict, or the path of a mesh file (read with
    mesh_from_file); `frame` a COMPAS Frame or its dict, placing the mesh in the world.
    """
    obj = {"id": str(object_id), "mesh": _mesh(mesh)}
    if frame is not None:
        obj["frame"] = to_data(frame)
    return obj


def _scene_objects(objects):
    """Normalizes objects: a list of dicts or (id, mesh[, frame]) tuples, or {id: mesh}."""
    if isinstance(objects, dict):
        if "id" in objects and "mesh" in objects:
            objects = [objects]
        else:
            objects = [(k, v) for k, v in objects.items()]
    result = []
    for item in objects:
        if isinstance(item, (list, tuple)):
            result.append(scene_object(*item))
        elif isinstance(item, dict):
            obj = to_data(dict((k, v) for k, v in item.items() if k != "mesh"))
            if "mesh" in item:
                obj["mesh"] = _mesh(item["mesh"])
            result.append(obj)
        else:
            raise TypeError("a scene object is a dict {\"id\", \"mesh\", \"frame\"?} or a tuple "
                            "(id, mesh[, frame]), got %s" % type(item).__name__)
    return result


def _is_number_list(value):
    return isinstance(value, (list, tuple)) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)


def configuration(value, joint_names=None):
    """A configuration for a request.

    `value` is a list of joint values (the robot's stacked order, or the order of
    `joint_names`), a COMPAS Configuration, or a dict already in API.md's shape.
    """
    if _is_number_list(value):
        config = {"joint_values": [float(v) for v in value]}
        if joint_names is not None:
            config["joint_names"] = list(joint_names)
        return config
    if hasattr(value, "tolist") and not _is_compas(value):
        return configuration(value.tolist(), joint_names)
    return to_data(value)


def _dtype(value):
    if isinstance(value, dict):
        return str(value.get("dtype", ""))
    if hasattr(value, "__dtype__"):
        return str(value.__dtype__)
    return str(getattr(value, "dtype", ""))


def _goal(goal):
    """A goal: a full configuration, or {group: Frame | joint values | {"frame"|"configuration"}}."""
    if _is_number_list(goal) or (not isinstance(goal, dict) and _is_compas(goal)):
        return configuration(goal)
    if not isinstance(goal, dict):
        raise TypeError("a goal is a configuration or a dict {group: goal}, got %s"
                        % type(goal).__name__)
    if "joint_values" in goal or "dtype" in goal:
        return to_data(goal)
    result = {}
    for group, target in goal.items():
        dtype = _dtype(target)
        if dtype.endswith("/Frame"):
            result[group] = {"frame": to_data(target)}
        elif _is_number_list(target) or dtype.endswith("/Configuration") or (
                isinstance(target, dict) and "joint_values" in target):
            result[group] = {"configuration": configuration(target)}
        else:
            result[group] = to_data(target)
    return result


def _inline_scene(scene):
    scene = dict(scene)
    if "objects" in scene:
        scene["objects"] = _scene_objects(scene["objects"])
    return to_data(scene)


# ----------------------------------------------------------------------------------------------
# Server-sent events


def parse_sse(lines):
    """Parses a server-sent event stream.

    Parameters
    ----------
    lines : iterable of bytes or str
        The stream's lines (a streaming HTTP response iterates this way).

    Yields
    ------
    tuple
        (event, data): the event name ("message" when none is given) and its data, decoded as
        JSON when it is JSON, else the text. Multi-line data is joined with newlines; comments
        (":") and the id/retry fields are skipped.
    """
    event, data = None, []
    for line in lines:
        if isinstance(line, bytes):
            line = line.decode("utf-8", "replace")
        line = line.rstrip("\r\n")
        if not line:
            if data:
                yield (event or "message", _sse_data("\n".join(data)))
            event, data = None, []
            continue
        if line.startswith(":"):
            continue
        field, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if field == "event":
            event = value
        elif field == "data":
            data.append(value)
    if data:  # a stream that closed without the final blank line
        yield (event or "message", _sse_data("\n".join(data)))


def _sse_data(text):
    try:
        return json.loads(text)
    except ValueError:
        return text


# ----------------------------------------------------------------------------------------------
# compas_fab and compas_rrc objects


def _trajectory_data(body):
    """The JointTrajectory data dict of a plan body, a trajectory envelope or bare data."""
    if isinstance(body, dict) and isinstance(body.get("trajectory"), dict):
        body = body["trajectory"]
    if not isinstance(body, dict):
        raise TypeError("expected a plan body or a JointTrajectory dict, got %s"
                        % type(body).__name__)
    for key in ("data", "value"):  # compas 2.x / compas 1.x envelopes
        if isinstance(body.get(key), dict):
            return body[key]
    if "points" in body:
        return body
    raise ValueError("not a JointTrajectory: expected \"trajectory\", \"data\", \"value\" or "
                     "\"points\"")


_CONFIGURATION_KEYS = ("joint_values", "joint_types", "joint_names")


def _configuration_data(config):
    """A Configuration's data with exactly its three keys: compas_robots builds it with
    cls(**data), so any other key (e.g. compas 0.x's "values") is a TypeError."""
    config = dict(config)
    config.setdefault("joint_values", config.get("values") or [])
    config.setdefault("joint_types", config.get("types") or [])
    config.setdefault("joint_names", [])
    return dict((key, config[key]) for key in _CONFIGURATION_KEYS)


def _compas_fab_data(data):
    """Trajectory data as both compas_fab 1.x (__from_data__) and 0.28 (from_data) read it."""
    data = dict(data)
    if isinstance(data.get("start_configuration"), dict):
        data["start_configuration"] = _configuration_data(data["start_configuration"])
    data.setdefault("joint_names", [])
    data.setdefault("attributes", {})
    data.setdefault("planning_time", -1)
    if data.get("attached_collision_meshes") is None:
        data["attached_collision_meshes"] = []
    return data


def joint_trajectory(body):
    """A compas_fab JointTrajectory from a plan body or a trajectory answer.

    `body` is the answer of plan()/get_plan() (its "trajectory"), of trajectory() in the
    compas_fab or compas_fab_0.28 format, or their data dict. With compas_fab importable the result is
    a compas_fab.robots.JointTrajectory (compas_fab 1.x: `JointTrajectory.__from_data__`; 0.x:
    `JointTrajectory.from_data`); without it, the data dict itself.
    """
    data = _trajectory_data(body)
    try:
        from compas_fab.robots import JointTrajectory
    except ImportError:
        return data
    data = _compas_fab_data(data)
    if hasattr(JointTrajectory, "__from_data__"):
        return JointTrajectory.__from_data__(data)
    return JointTrajectory.from_data(data)


def _rrc_zone(zone_type, zone):
    if zone is None:
        zone = "FINE"
    if isinstance(zone, (int, float)) and not isinstance(zone, bool):
        return zone
    name = str(zone).strip().upper()
    if not hasattr(zone_type, name):
        raise ValueError("unknown compas_rrc zone %r (expected FINE, Z0, Z1, Z5, Z10, ...)" % zone)
    return getattr(zone_type, name)


def rrc_instructions(rrc_body, robot="robot1"):
    """The instructions of one robot of an rrc trajectory, for compas_rrc.

    Parameters
    ----------
    rrc_body : dict
        The answer of trajectory(plan_id, format="rrc").
    robot : str
        The group: "robot1" or "robot2".

    Returns
    -------
    list
        With compas_rrc importable, one compas_rrc.MoveToJoints(joints, ext_axes, speed, zone) per
        "MoveToJoints" instruction (joints in degrees, external axes in mm, speed in mm/s, the zone
        string turned into the compas_rrc.Zone constant: "FINE" -> Zone.FINE, "Z5" -> Zone.Z5);
        other instructions, and everything without compas_rrc, as their dicts.

    Raises
    ------
    KeyError
        When the body has no such robot.
    """
    robots = rrc_body.get("robots", rrc_body)
    if robot not in robots:
        raise KeyError("no robot %r in the rrc trajectory (it has %s)"
                       % (robot, ", ".join(sorted(robots))))
    instructions = robots[robot].get("instructions") or []
    try:
        from compas_rrc.motion import MoveToJoints, Zone
    except ImportError:
        return [dict(i) for i in instructions]
    result = []
    for instruction in instructions:
        if instruction.get("instruction", "MoveToJoints") != "MoveToJoints":
            result.append(dict(instruction))
            continue
        result.append(MoveToJoints(
            list(instruction["joints"]), list(instruction.get("ext_axes") or []),
            instruction["speed"], _rrc_zone(Zone, instruction.get("zone"))))
    return result


def _request_done_feedback(instruction):
    # compas_rrc answers (and resolves the send() future) only for feedback_level > 0; 1 is
    # FeedbackLevel.DONE: "the robot has executed the procedure".
    if isinstance(instruction, dict):
        instruction["feedback_level"] = 1
    else:
        instruction.feedback_level = 1


def rrc_send(rrc_body, clients, timeout=None):
    """Sends every robot's instructions of an rrc trajectory, keeping its sync points.

    compas_rrc 2.0.0 has no instruction that makes two robots wait for each other, so the sync
    points are kept here: for each point of rrc_body["sync"] in order, every robot's instructions
    up to its named one are sent at once (send(), non-blocking; the named one with completion
    feedback), then this waits until every robot reports its named one done before sending the
    instructions after it. The instructions before a point stream without waiting, so the robots
    fly through their zones as planned.

    Parameters
    ----------
    rrc_body : dict
        The answer of trajectory(plan_id, format="rrc").
    clients : dict
        A compas_rrc.AbbClient (or anything with send(instruction) -> future with result(timeout))
        per robot, e.g. {"robot1": AbbClient(ros, "/rob1"), "robot2": AbbClient(ros, "/rob2")}.
    timeout : float, optional
        Seconds to wait for each robot at each sync point (default: no limit); compas_rrc raises
        its TimeoutException when exceeded.

    Returns
    -------
    dict
        The number of instructions sent per robot.

    Raises
    ------
    ValueError
        When the robots of `clients` and of the body differ, or a sync point names an index out of
        range or before the previous point's.
    """
    robots = sorted(rrc_body.get("robots", {}))
    if sorted(clients) != robots:
        raise ValueError("rrc_send: clients for %s, the trajectory has %s"
                         % (", ".join(sorted(clients)) or "none", ", ".join(robots) or "none"))
    instructions = dict((robot, rrc_instructions(rrc_body, robot)) for robot in robots)
    sent = dict((robot, 0) for robot in robots)
    points = list(rrc_body.get("sync") or [])
    for point in points:
        name = point.get("name", "?")
        targets = point.get("instructions") or {}
        for robot in robots:
            if robot not in targets:
                raise ValueError("rrc_send: sync point %r names no instruction of %s" % (name, robot))
            index = targets[robot]
            if not isinstance(index, int) or not sent[robot] <= index < len(instructions[robot]):
                raise ValueError("rrc_send: sync point %r: %s index %r outside [%d, %d)"
                                 % (name, robot, index, sent[robot], len(instructions[robot])))
        futures = {}
        for robot in robots:
            index = targets[robot]
            _request_done_feedback(instructions[robot][index])
            for k in range(sent[robot], index + 1):
                future = clients[robot].send(instructions[robot][k])
            futures[robot] = future
            sent[robot] = index + 1
        for robot in robots:
            futures[robot].result(timeout)
    for robot in robots:  # whatever follows the last point
        for k in range(sent[robot], len(instructions[robot])):
            clients[robot].send(instructions[robot][k])
        sent[robot] = len(instructions[robot])
    return sent


def measurement_from_rrc(t, robot_joints, external_axes, joint_names, sigma=None):
    """A measurement for execute() from compas_rrc joint feedback of one robot.

    compas_rrc's GetJoints answers the arm's six joints in degrees (RobotJoints) and the external
    axes in mm (ExternalAxes: the gantry's X, Y and Z). This turns them into the group's joint
    values in radians and metres, in the group's order: a joint named ..._EA_X, _EA_Y or _EA_Z
    takes external axis 1, 2 or 3, and one ending in _1 .. _6 takes that arm joint (the same
    mapping as the rrc trajectory format).

    Parameters
    ----------
    t : float
        Execution time (s from the execution's start).
    robot_joints : compas_rrc.RobotJoints or sequence of 6 floats (degrees)
    external_axes : compas_rrc.ExternalAxes or sequence of floats (mm)
    joint_names : list of str
        The group's joints in order, e.g. client.robots()["robots"][0]["groups"]["robot1"].
    sigma : float or list, optional
        The measurement's standard deviation (rad or m); the server's defaults otherwise.

    Returns
    -------
    dict
        {"t", "joint_values", "sigma"?}; add the group measured, e.g.
        dict(measurement_from_rrc(...), group="robot1"), unless it is the whole robot.

    Raises
    ------
    ValueError
        For a joint name that fits neither kind, or too few values.
    """
    joints = [float(v) for v in (getattr(robot_joints, "values", None) or robot_joints)]
    axes = [float(v) for v in (getattr(external_axes, "values", None) or external_axes)]
    values = []
    for name in joint_names:
        axis = next((k for k, suffix in enumerate(("_EA_X", "_EA_Y", "_EA_Z"))
                     if name.endswith(suffix)), None)
        if axis is not None:
            if axis >= len(axes):
                raise ValueError("measurement_from_rrc: %s needs external axis %d, got %d axes"
                                 % (name, axis + 1, len(axes)))
            values.append(axes[axis] / 1000.0)
        elif len(name) >= 2 and name[-2] == "_" and name[-1] in "123456":
            k = int(name[-1]) - 1
            if k >= len(joints):
                raise ValueError("measurement_from_rrc: %s needs robot joint %d, got %d"
                                 % (name, k + 1, len(joints)))
            values.append(math.radians(joints[k]))
        else:
            raise ValueError("measurement_from_rrc: joint %r is neither a gantry axis (_EA_X, "
                             "_EA_Y, _EA_Z) nor an arm joint (_1 .. _6)" % name)
    out = {"t": float(t), "joint_values": values}
    if sigma is not None:
        out["sigma"] = sigma
    return out


# ----------------------------------------------------------------------------------------------
# The client


def _is_loopback(host):
    return host in ("localhost", "::1") or (host or "").startswith("127.")


class CastClient(object):
    """A client of one cast-server.

    Parameters
    ----------
    base_url : str
        The server, e.g. "http://127.0.0.1:8080" (a trailing "/v1" is accepted too).
    token : str, optional
        The bearer token of a server started with --token; defaults to $CAST_TOKEN.
    timeout : float, optional
        Seconds to wait for a connection or a read, per request (default 120). A synchronous
        plan waits for the planner, so keep it above the plan's time_limit_s.

    Requests to a loopback address bypass any HTTP proxy configured in the environment.
    """

    def __init__(self, base_url=DEFAULT_URL, token=None, timeout=DEFAULT_TIMEOUT_S):
        base_url = (base_url or DEFAULT_URL).rstrip("/")
        if base_url.endswith("/v1"):
            base_url = base_url[:-3]
        if "://" not in base_url:
            base_url = "http://" + base_url
        self.base_url = base_url
        self.token = token if token is not None else (os.environ.get("CAST_TOKEN") or None)
        self.timeout = timeout
        host = urllib.parse.urlsplit(base_url).hostname
        handlers = [urllib.request.ProxyHandler({})] if _is_loopback(host) else []
        self._opener = urllib.request.build_opener(*handlers)

    def __repr__(self):
        return "CastClient(%r)" % self.base_url

    # -- transport ----------------------------------------------------------------------------

    def _open(self, method, path, body=None, query=None, accept="application/json",
              timeout=None):
        url = self.base_url + path
        if query:
            pairs = [(k, v) for k, v in query.items() if v is not None]
            if pairs:
                url += "?" + urllib.parse.urlencode(pairs)
        headers = {"Accept": accept, "User-Agent": "cast-client-python/" + __version__}
        data = None
        if body is not None:
            data = json.dumps(body, allow_nan=False, separators=(",", ":")).encode("utf-8")
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        request = urllib.request.Request(url, data=data, headers=headers, method=method)
        try:
            return self._opener.open(request, timeout=timeout or self.timeout)
        except urllib.error.HTTPError as e:
            try:
                payload = e.read()
            except (OSError, http.client.HTTPException):
                payload = b""
            finally:
                e.close()
            raise CastError.from_response(e.code, payload, e.headers, method, url) from None
        except urllib.error.URLError as e:
            raise CastConnectionError("cannot reach cast-server at %s: %s"
                                      % (self.base_url, e.reason), method, url) from None
        except (socket.timeout, OSError, http.client.HTTPException) as e:
            raise CastConnectionError("request to cast-server failed: %s" % (e or type(e)),
                                      method, url) from None

    def _call(self, method, path, body=None, query=None, accept="application/json",
              text=False, timeout=None):
        response = self._open(method, path, body, query, accept, timeout)
        url = response.geturl()
        try:
            payload = response.read()
        except (socket.timeout, OSError, http.client.HTTPException) as e:
            raise CastConnectionError("reading the answer of cast-server failed: %s" % e,
                                      method, url)
        finally:
            response.close()
        if text:
            return payload.decode("utf-8")
        try:
            return json.loads(payload.decode("utf-8"))
        except (ValueError, UnicodeDecodeError):
            raise CastError("cast-server answered with invalid JSON: %r" % payload[:200],
                            status=response.status, method=method, url=url)

    def _get(self, path, query=None):
        return self._call("GET", path, query=query)

    def _post(self, path, body, timeout=None):
        return self._call("POST", path, body=body, timeout=timeout)

    @staticmethod
    def _id(value):
        """An id for a path: a string, or an answer that carries one (a plan, an execution)."""
        if isinstance(value, dict):
            value = value.get("id", value.get("execution"))
        return urllib.parse.quote(str(value), safe="")

    # -- service ------------------------------------------------------------------------------

    def health(self):
        """GET /v1/health -> {"status": "ok", "version", "uptime_s"} (open without a token)."""
        return self._get("/v1/health")

    def version(self):
        """GET /v1/version -> {"version"}."""
        return self._get("/v1/version")

    def metrics(self):
        """GET /metrics -> the Prometheus text."""
        return self._call("GET", "/metrics", accept="text/plain", text=True)

    # -- robots -------------------------------------------------------------------------------

    def robots(self):
        """GET /v1/robots -> the list of robots [{"id", "dof", "groups", "state"}]."""
        return self._get("/v1/robots")["robots"]

    def robot(self, robot_id="bar_lab"):
        """GET /v1/robots/{id} -> {"id", "dof", "joints", "groups", "links", "tools", "state",
        "fit", "warnings", "spheres", ...}."""
        return self._get("/v1/robots/" + self._id(robot_id))

    def create_robot(self, urdf, srdf_path=None, package_dirs=None, robot_id=None, cast=None,
                     wait=True, timeout=None, on_progress=None):
        """POST /v1/robots: uploads a cell and (by default) waits for its sphere fit.

        Parameters
        ----------
        urdf : str or compas_robots.RobotModel
            The URDF file (its meshes read as robot_upload() says), or a RobotModel with its
            geometry loaded (robot_upload_from_model()).
        srdf_path : str, optional
            The SRDF file (MoveIt's groups, end effectors, states and disabled collisions).
        package_dirs : dict, optional
            {package name: folder} for package:// URIs not found next to the URDF.
        robot_id : str, optional
            The robot's id (1-64 of [A-Za-z0-9_-]); the server names it otherwise.
        cast : dict, optional
            What neither file says: {"groups", "tools", "accelerations", "spheres", "cables"}
            (docs/API.md, "Robots").
        wait : bool
            Wait for the fit job (its progress to `on_progress(job)`).

        Returns
        -------
        dict
            GET /v1/robots/{id} once fitted ("state": "ready" with the fit's report, or
            "failed" with "error"); without `wait`, the answer {"robot", "job"}.
        """
        if isinstance(urdf, (str, os.PathLike)):
            body = robot_upload(urdf, srdf_path, package_dirs, robot_id, cast)
        else:
            srdf = None
            if srdf_path is not None:
                with open(os.fspath(srdf_path), "r", encoding="utf-8") as f:
                    srdf = f.read()
            body = robot_upload_from_model(urdf, srdf, robot_id, cast)
        self._send_known_meshes_by_digest(body)
        answer = self._post("/v1/robots", body)
        if not wait:
            return answer
        self.wait(answer["job"], on_progress=on_progress, timeout=timeout)
        return self.robot(answer["robot"]["id"])

    def known_meshes(self, digests):
        """POST /v1/meshes/known -> the digests (of mesh_digest()) of mesh values this server
        was sent before: an upload may send those as {"sha256": digest} instead."""
        return self._post("/v1/meshes/known", {"sha256": list(digests)})["known"]

    def _send_known_meshes_by_digest(self, body):
        """Replaces the meshes of an upload body the server has by their digests (a server
        without /v1/meshes/known gets them all)."""
        digests = dict((uri, mesh_digest(value)) for uri, value in body["meshes"].items())
        known = set()
        for start in range(0, len(digests), 1000):
            chunk = list(digests.values())[start:start + 1000]
            try:
                known.update(self.known_meshes(chunk))
            except CastError as e:
                if e.status == 404:
                    return
                raise
        for uri, digest in digests.items():
            if digest in known:
                body["meshes"][uri] = {"sha256": digest}

    def delete_robot(self, robot_id):
        """DELETE /v1/robots/{id}: an uploaded robot no stored scene uses (409 otherwise)."""
        return self._call("DELETE", "/v1/robots/" + self._id(robot_id))

    def robot_meshes(self, robot_id="bar_lab", links=None, geometry="collision"):
        """GET /v1/robots/{id}/meshes -> {link name: mesh}, each link's collision mesh (or with
        geometry="visual" its visual mesh, the collision mesh where it has none) in its own
        frame (m): a compas.datastructures.Mesh when compas is importable, else
        {"vertices", "faces"}. Pose them with poses(); `links` (names) selects some."""
        query = {"links": ",".join(links)} if links else {}
        if geometry != "collision":
            query["geometry"] = geometry
        meshes = self._get("/v1/robots/%s/meshes" % self._id(robot_id), query or None)["links"]
        try:
            from compas.datastructures import Mesh
        except ImportError:
            return meshes
        return dict((name, Mesh.from_vertices_and_faces(m["vertices"], m["faces"]))
                    for name, m in meshes.items())

    @staticmethod
    def _joint_values_text(joint_values):
        values = configuration(joint_values)
        if "joint_values" not in values:
            values = values.get("data") or values.get("value") or values
        return ",".join(repr(float(v)) for v in values["joint_values"])

    def spheres(self, robot_id, joint_values):
        """GET /v1/robots/{id}/spheres -> [{"link", "center": [x, y, z], "radius"}].

        The collision spheres in the world frame (m) at `joint_values` (all the robot's joints in
        its stacked order: a list, a COMPAS Configuration or {"joint_values"}), e.g. to draw them
        in Rhino.
        """
        return self._get("/v1/robots/%s/spheres" % self._id(robot_id),
                         {"joint_values": self._joint_values_text(joint_values)})["spheres"]

    def cable(self, robot_id, joint_values):
        """GET /v1/robots/{id}/cable -> [{"name", "group", "frame", "radius_m", "model", ...}].

        Every cable housing of the robot at `joint_values` (as spheres()), world frame, metres, to
        draw in Grasshopper: a learned curve ("model": "curve") has "learned", "test_p99_m" and
        "branches": [{"points": [[x, y, z], ...]}] from its first attachment to its second (one
        polyline per rest shape the model predicts); an envelope ("model": "envelope", the tool
        loop) has "spheres": [{"center": [x, y, z], "radius"}].
        """
        return self._get("/v1/robots/%s/cable" % self._id(robot_id),
                         {"joint_values": self._joint_values_text(joint_values)})["cables"]

    # -- scenes -------------------------------------------------------------------------------

    def create_scene(self, robot, objects, field=None, units=None):
        """POST /v1/scenes -> {"id", "revision": 1, "objects": [{"id", "triangles"}], "field"}.

        Parameters
        ----------
        robot : str
            The robot id, e.g. "bar_lab".
        objects : list or dict
            Dicts {"id", "mesh", "frame"?} or tuples (id, mesh[, frame]), or a dict {id: mesh};
            a mesh is a COMPAS Mesh or Box, a dict, or a mesh file path (see mesh_from_file).
        field : dict, optional
            {"cell_m", "min": [x, y, z], "max": [x, y, z]} (default: around the objects).
        units : str, optional
            "m" (default) or "mm" for the geometry.
        """
        body = {"robot": robot, "objects": _scene_objects(objects)}
        if field is not None:
            body["field"] = to_data(field)
        if units is not None:
            body["units"] = units
        return self._post("/v1/scenes", body)

    def add_objects(self, scene_id, objects, units=None):
        """POST /v1/scenes/{id}/objects -> {"id", "revision": r + 1, "objects", "field"}.

        `objects` as in create_scene. An id already in the scene raises CastError (409).
        """
        body = {"objects": _scene_objects(objects)}
        if units is not None:
            body["units"] = units
        return self._post("/v1/scenes/%s/objects" % self._id(scene_id), body)

    def remove_object(self, scene_id, object_id):
        """DELETE /v1/scenes/{id}/objects/{object_id} -> {"id", "revision": r + 1, ...}."""
        return self._call("DELETE", "/v1/scenes/%s/objects/%s"
                          % (self._id(scene_id), self._id(object_id)))

    def scene(self, scene_id, revision=None):
        """GET /v1/scenes/{id}[?revision=r] -> {"id", "robot", "revision", "latest_revision",
        "objects", "field"}."""
        return self._get("/v1/scenes/" + self._id(scene_id), {"revision": revision})

    def scenes(self):
        """GET /v1/scenes -> the list of scenes [{"id", "robot", "revision"}]."""
        return self._get("/v1/scenes")["scenes"]

    # -- plans --------------------------------------------------------------------------------

    @staticmethod
    def plan_body(scene, start, goal, attached=None, options=None, revision=None, tool=None):
        """The body of POST /v1/plans from its parts (see plan())."""
        body = {"scene": scene if isinstance(scene, str) else _inline_scene(scene),
                "start": configuration(start), "goal": _goal(goal)}
        if revision is not None:
            body["revision"] = int(revision)
        if attached is not None:
            body["attached"] = to_data(attached)
        if options is not None:
            body["options"] = to_data(options)
        if tool is not None:
            body["tool"] = tool
        return body

    def plan(self, scene, start, goal, attached=None, options=None, revision=None, tool=None,
             timeout=None):
        """POST /v1/plans, synchronously: waits for the planner.

        Parameters
        ----------
        scene : str or dict
            A scene id, or an inline scene {"robot", "objects", "field"?, "units"?}.
        start : list, COMPAS Configuration or dict
            The start configuration (all joints).
        goal : dict, list or COMPAS Configuration
            {"robot1": Frame | joint values | {"frame": ...} | {"configuration": ...},
            "robot2": ...} (groups left out stay), or one full configuration. COMPAS Frames are
            tool-centre-point frames in world coordinates.
        attached : list, optional
            [{"object", "link", "frame"?}]: scene objects carried by a link.
        options : dict, optional
            Planner options (clearance_m, speed_scale, rate_hz, seed, time_limit_s, ...).
        revision : int, optional
            The scene revision to plan in (default: the latest).
        timeout : float, optional
            Overrides the client's timeout for this request.

        Returns
        -------
        dict
            {"id": "p_...", "status": "succeeded", "trajectory", "duration_s", "timing_ms",
            "clearance_m", "mesh_clearance_m", "iterations", "warnings", ...}.

        Raises
        ------
        CastError
            400 for a bad request (`path` names the field); 422 when planning failed, with
            `name` (NO_IK_SOLUTION, GOAL_IN_COLLISION, ...) and `plan_id` of the stored plan.
        """
        body = self.plan_body(scene, start, goal, attached, options, revision, tool)
        return self._post("/v1/plans", body, timeout)

    def plan_async(self, scene, start, goal, attached=None, options=None, revision=None,
                   tool=None):
        """POST /v1/plans with "async": true -> {"job": "j_...", "plan": "p_..."} at once.

        Arguments as plan(). Follow the job with wait(), events() or job().
        """
        body = self.plan_body(scene, start, goal, attached, options, revision, tool)
        body["async"] = True
        return self._post("/v1/plans", body)

    def plan_request(self, body, timeout=None):
        """POST /v1/plans with a prepared body (e.g. examples/post_and_lintel/plan.json):
        the plan (sync) or {"job", "plan"} when the body has "async": true."""
        return self._post("/v1/plans", to_data(body), timeout)

    def get_plan(self, plan_id):
        """GET /v1/plans/{id} -> the plan's latest revision (the sync answer's shape; "status"
        is "queued", "running", "succeeded", "failed" or "cancelled")."""
        return self._get("/v1/plans/" + self._id(plan_id))

    def poses(self, plan_id, times, links=None):
        """GET /v1/plans/{id}/poses: the robot posed at `times` (s), for drawing it.

        Parameters
        ----------
        times : float or list of float
            Execution times within [0, duration], at most 1000.
        links : list of str, optional
            Link names (default: every link).

        Returns
        -------
        list
            One {"t", "joint_values", "links": {name: {"matrix", "frame"}}, "tools": {...}} per
            time, in the world frame (m).
        """
        if isinstance(times, (int, float)):
            times = [times]
        query = {"t": ",".join(repr(float(t)) for t in times)}
        if links:
            query["links"] = ",".join(links)
        return self._get("/v1/plans/" + self._id(plan_id) + "/poses", query)["poses"]

    def trajectory(self, plan_id, format="compas_fab", rate_hz=None, from_s=None, to_s=None):
        """GET /v1/plans/{id}/trajectory in one format.

        Parameters
        ----------
        format : str
            "compas_fab" (compas 2.x JointTrajectory envelope, read by compas_fab 1.x),
            "compas_fab_0.28" (the compas 1.x envelope, read by compas_fab 0.28 and older;
            "compas_fab1" is its old name), "rrc" (per-robot compas_rrc MoveToJoints instructions, see
            rrc_instructions()) or "csv".
        rate_hz : float, optional
            Resampling rate (default: the plan's, 50).
        from_s, to_s : float, optional
            Only this part (execution time; default: from the start, to the end), for reading a
            long trajectory in pages: at a given rate, each answer holds at most 200000 samples.

        Returns
        -------
        dict, or str for "csv"
        """
        if format not in TRAJECTORY_FORMATS:
            raise ValueError("format must be one of %s, got %r"
                             % (", ".join(TRAJECTORY_FORMATS), format))
        path = "/v1/plans/%s/trajectory" % self._id(plan_id)
        query = {"format": format, "rate_hz": rate_hz, "from_s": from_s, "to_s": to_s}
        if format == "csv":
            return self._call("GET", path, query=query, accept="text/csv", text=True)
        return self._get(path, query)

    # -- executions ---------------------------------------------------------------------------

    def start_execution(self, plan_id, format="compas_fab"):
        """POST /v1/plans/{id}/executions -> {"execution", "plan", "state", "remainder"}: the
        plan's trajectory is the first remainder (revision 1, from t = 0)."""
        return self._call("POST", "/v1/plans/%s/executions" % self._id(plan_id), body={},
                          query={"format": format})

    def measure(self, execution_id, measurements, format="compas_fab"):
        """POST /v1/executions/{id}/measurements: one measurement dict or a list of them (one
        batch) -> the update (API.md "Executions"): "replanned", "refused", "deviation",
        "clearance_m", "update_ms" and the "remainder" to execute from its "start_s".

        Raises CastError 409 MEASUREMENT_OUT_OF_ORDER, 422 MEASUREMENT_FAR_FROM_PLAN."""
        batch = measurements if isinstance(measurements, list) else [measurements]
        return self._call("POST", "/v1/executions/%s/measurements" % self._id(execution_id),
                          body={"measurements": to_data(batch)}, query={"format": format})

    def execution(self, execution_id):
        """GET /v1/executions/{id} -> its state, batches, current remainder and estimate."""
        return self._get("/v1/executions/" + self._id(execution_id))

    def execution_events(self, execution_id, timeout=None):
        """GET /v1/executions/{id}/events: yields (event, data) as they come: "started",
        "update" (an update's answer), "certificate" (a remainder's mesh certificate), and
        finally "ended", after which the generator ends."""
        return self._event_stream("/v1/executions/%s/events" % self._id(execution_id),
                                  "execution %s" % execution_id, timeout)

    def end_execution(self, execution_id):
        """DELETE /v1/executions/{id}: ends it (CastError 409 when it had ended)."""
        return self._call("DELETE", "/v1/executions/" + self._id(execution_id))

    def execute(self, plan_id, measurements, on_update=None, format="compas_fab", end=True):
        """Executes a plan with streamed measurements.

        Parameters
        ----------
        plan_id : str or dict
            The plan (or its answer).
        measurements : iterable or callable
            Either an iterable of measurements (dicts as in API.md, or lists of them, each list
            one batch), or a callable `next_measurements(remainder)` called with the remainder
            being executed (the start's, then each update's) that returns the next measurement
            or batch, or None to stop. Measurement times are execution times.
        on_update : callable, optional
            Called with every update's answer.
        end : bool
            End the execution (DELETE) when the measurements stop (also after an error).

        Returns
        -------
        dict
            {"execution": id, "updates": [answers], "remainder": the last remainder offered}.
        """
        started = self.start_execution(plan_id, format=format)
        execution_id = started["execution"]
        remainder = started["remainder"]
        updates = []

        def batches():
            if callable(measurements):
                while True:
                    batch = measurements(remainder)
                    if batch is None:
                        return
                    yield batch
            else:
                for batch in measurements:
                    yield batch

        try:
            for batch in batches():
                update = self.measure(execution_id, batch, format=format)
                remainder = update["remainder"]
                updates.append(update)
                if on_update is not None:
                    on_update(update)
        finally:
            if end:
                self.end_execution(execution_id)
        return {"execution": execution_id, "updates": updates, "remainder": remainder}

    # -- jobs ---------------------------------------------------------------------------------

    def job(self, job_id):
        """GET /v1/jobs/{id} -> {"id", "kind", "state", "progress": {"stage", "fraction"},
        "plan" | "assembly", "error"?}."""
        return self._get("/v1/jobs/" + self._id(job_id))

    def cancel(self, job_id):
        """DELETE /v1/jobs/{id} -> the job: a queued job is "cancelled" at once, a running one
        stops at the planner's next check (wait() for it). A finished job raises CastError 409."""
        return self._call("DELETE", "/v1/jobs/" + self._id(job_id))

    def events(self, job_id, timeout=None):
        """GET /v1/jobs/{id}/events: the job's server-sent events as they come.

        Yields (event, data) tuples: ("progress", job dict) on every change, finally
        ("done", job dict); the generator ends when the server closes the stream. `timeout`
        (default: the client's) bounds the wait for each line.
        """
        return self._event_stream("/v1/jobs/%s/events" % self._id(job_id), "job %s" % job_id,
                                  timeout)

    def _event_stream(self, path, what, timeout):
        # The request is made at the first next(), like the generators these calls were.
        response = self._open("GET", path, accept="text/event-stream", timeout=timeout)
        try:
            for item in parse_sse(response):
                yield item
        except (socket.timeout, OSError, http.client.HTTPException) as e:
            raise CastConnectionError("the event stream of %s broke: %s" % (what, e), "GET",
                                      response.geturl())
        finally:
            response.close()

    def wait(self, job_id, on_progress=None, timeout=None, poll_interval=0.5):
        """Waits until a job is finished and returns its final job dict.

        Follows the job's event stream, and polls GET /v1/jobs/{id} when the stream is not
        available or breaks off. `on_progress(job)` is called with the job dict on each change.
        The returned job's "state" is "succeeded", "failed" (with "error") or "cancelled";
        waiting does not raise for these.

        Raises
        ------
        CastError
            With name "CLIENT_TIMEOUT" when `timeout` seconds pass first; the server's error
            when the job is unknown.
        """
        deadline = None if timeout is None else time.time() + timeout

        def check_deadline():
            if deadline is not None and time.time() > deadline:
                raise CastError("job %s did not finish within %s s" % (job_id, timeout),
                                name="CLIENT_TIMEOUT")

        try:
            read_timeout = self.timeout
            if deadline is not None:
                read_timeout = max(0.1, min(read_timeout or timeout, timeout))
            for event, data in self.events(job_id, timeout=read_timeout):
                if event == "done":
                    if isinstance(data, dict) and data.get("state") in TERMINAL_STATES:
                        return data
                    break
                if event == "progress" and isinstance(data, dict):
                    if on_progress is not None:
                        on_progress(data)
                    if data.get("state") in TERMINAL_STATES:
                        return data
                check_deadline()
        except CastError as e:
            if e.status == 401 or e.name == "CLIENT_TIMEOUT":
                raise
            # No stream (older server, a proxy) or a broken one: poll below.
        last = None
        while True:
            job = self.job(job_id)
            if job.get("state") in TERMINAL_STATES:
                return job
            seen = (job.get("state"), json.dumps(job.get("progress"), sort_keys=True))
            if on_progress is not None and seen != last:
                on_progress(job)
            last = seen
            check_deadline()
            time.sleep(poll_interval)

    # -- assemblies ---------------------------------------------------------------------------

    def assemble_async(self, assembly):
        """POST /v1/assemblies -> {"job": "j_...", "assembly": "a_..."}.

        `assembly` is the `cast assemble` input (a dict, e.g. examples/post_and_lintel/
        assembly.json loaded with json): robot, objects, field?, units?, start, options?, steps.
        """
        body = dict(assembly)
        if "objects" in body:
            body["objects"] = _scene_objects(body["objects"])
        return self._post("/v1/assemblies", to_data(body))

    def assembly_from_timber_model(self, model, units="mm", robot="bar_lab", cell=None):
        """POST /v1/assemblies/from-timber -> the assembly that builds a compas_timber model.

        `model` is a TimberModel: a compas_timber ``TimberModel`` object (its ``__dtype__`` and
        ``__data__`` are sent), its JSON as a dict, or the path of a JSON file compas_timber
        wrote. `units` are the
        model's ("mm", compas_timber's, or "m"); `cell` places it and sizes the rack and tools
        (docs/timber.md: "origin", "yaw_deg", "table_top_m", "rack_xy", ...). The answer:
        {"assembly": the assembly (give it to assemble()), "beams": the beams' guids in the
        order they go in, "nails", "maneuvers", "warnings"}. A beam that cannot be built is a
        CastError (400) whose path names it (/model/data/elements/<guid>).
        """
        if isinstance(model, str):
            with open(model) as f:
                model = json.load(f)
        elif not isinstance(model, dict):
            model = to_data(model)  # a compas_timber TimberModel: its {"dtype", "data"}
        body = {"model": model, "units": units, "robot": robot}
        if cell is not None:
            body["cell"] = cell
        return self._post("/v1/assemblies/from-timber", body)

    def assembly(self, assembly_id):
        """GET /v1/assemblies/{id} -> {"id", "state", "result"?: {"status", "maneuvers",
        "steps", "final", ...}}."""
        return self._get("/v1/assemblies/" + self._id(assembly_id))

    def assemble(self, assembly, on_progress=None, timeout=None):
        """Runs an assembly sequence on the server and returns the final assembly body.

        Submits it (assemble_async), waits for the job (on_progress(job) on each change) and
        returns GET /v1/assemblies/{id}. Each maneuver with a trajectory in its result names a
        plan ("plan": "p_..."), whose trajectory() gives every format.
        """
        submitted = self.assemble_async(assembly)
        self.wait(submitted["job"], on_progress=on_progress, timeout=timeout)
        return self.assembly(submitted["assembly"])


# ----------------------------------------------------------------------------------------------
# A small command line: python cast_client.py [--url URL] COMMAND ...


def _main(argv=None):
    import argparse
    import sys

    parser = argparse.ArgumentParser(description="cast-server client")
    parser.add_argument("--url", default=os.environ.get("CAST_URL", DEFAULT_URL))
    commands = parser.add_subparsers(dest="command")
    commands.add_parser("health")
    commands.add_parser("robots")
    spheres = commands.add_parser("spheres")
    spheres.add_argument("joint_values", help="comma-separated, all joints")
    spheres.add_argument("--robot", default="bar_lab")
    plan = commands.add_parser("plan", help="POST a plan request file and print the answer")
    plan.add_argument("file")
    assemble = commands.add_parser("assemble", help="run an assembly file, print the result")
    assemble.add_argument("file")
    trajectory = commands.add_parser("trajectory")
    trajectory.add_argument("plan_id")
    trajectory.add_argument("--format", default="compas_fab", choices=TRAJECTORY_FORMATS)
    trajectory.add_argument("--rate-hz", type=float)
    args = parser.parse_args(argv)
    client = CastClient(args.url)

    def progress(job):
        p = job.get("progress") or {}
        sys.stderr.write("%s %s %.0f%%\n" % (job.get("state"), p.get("stage", ""),
                                              100.0 * (p.get("fraction") or 0.0)))

    try:
        if args.command == "health":
            result = client.health()
        elif args.command == "robots":
            result = client.robots()
        elif args.command == "spheres":
            result = client.spheres(args.robot, [float(v) for v in args.joint_values.split(",")])
        elif args.command == "plan":
            with open(args.file) as f:
                result = client.plan_request(json.load(f))
        elif args.command == "assemble":
            with open(args.file) as f:
                result = client.assemble(json.load(f), on_progress=progress)
        elif args.command == "trajectory":
            result = client.trajectory(args.plan_id, args.format, args.rate_hz)
        else:
            parser.print_help()
            return 2
    except CastError as e:
        sys.stderr.write("cast_client: %s\n" % e)
        return 1
    try:
        if isinstance(result, str):
            sys.stdout.write(result)
        else:
            json.dump(result, sys.stdout, indent=1)
            sys.stdout.write("\n")
        sys.stdout.flush()
    except BrokenPipeError:  # piped into head: quiet, also at the interpreter's final flush
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
