"""A lab's own cell on the server: its URDF (a file path, or a compas_robots RobotModel with its
geometry loaded), its SRDF and the mesh files the URDF names, uploaded once and fitted; the
robot id goes to CAST Scene."""
import Grasshopper

import cast_gh


def _package_dirs(entries):
    dirs = {}
    for entry in entries or []:
        name, equals, folder = str(entry).partition("=")
        if not equals or not name or not folder:
            raise ValueError("package_dirs: expected NAME=FOLDER, got %r" % entry)
        dirs[name] = folder
    return dirs


class CastRobot(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, urdf, srdf, package_dirs, robot_id, upload):
        if not urdf:
            cast_gh.remark(ghenv, "connect a URDF file or a compas_robots RobotModel")  # noqa: F821
            return None, None, None, None
        try:
            dirs = _package_dirs(package_dirs)
        except ValueError as error:
            cast_gh.fail(ghenv, error)  # noqa: F821
            return None, None, None, None
        # What identifies the cell for the cache: its file, or the model's URDF text.
        source = urdf if isinstance(urdf, str) else urdf.to_urdf_string()
        if isinstance(source, bytes):
            source = source.decode("utf-8")
        inputs = [settings, source, srdf, sorted(dirs.items()), robot_id]

        def create():
            client = cast_gh.client(settings)
            return client.create_robot(urdf, srdf or None, dirs, robot_id or None)

        if not upload:
            robot = cast_gh.last(ghenv.Component.InstanceGuid)  # noqa: F821
            if robot is None:
                cast_gh.remark(ghenv, "set upload to send the cell")  # noqa: F821
                return None, None, None, None
        else:
            try:
                robot = cast_gh.cached(ghenv.Component.InstanceGuid, inputs, create)  # noqa: F821
            except Exception as error:
                cast_gh.fail(ghenv, error)  # noqa: F821
                return None, None, None, None
        warnings = list(robot.get("warnings") or [])
        for warning in warnings:
            cast_gh.warn(ghenv, warning)  # noqa: F821
        if robot["state"] == "failed":
            cast_gh.fail(ghenv, robot["error"]["message"])  # noqa: F821
        groups = ["%s: %s" % (name, ", ".join(joints)) for name, joints in robot["groups"].items()]
        return robot["id"], robot["state"], groups, warnings
