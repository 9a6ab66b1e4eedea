"""A planned trajectory to look at: the robots' link meshes posed at a time (scrub `t`, 0..1 of
the duration), the tool-centre paths of its tools as polylines, the predicted cable housings at
that time (one polyline per branch of every learned hose), and the plan's clearance."""
import Grasshopper

import cast_gh

PATH_SAMPLES = 60


class CastTrajectory(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, plan_id, t):
        if not plan_id:
            cast_gh.remark(ghenv, "connect a plan id")  # noqa: F821
            return None, None, None, None, None
        client = cast_gh.client(settings)
        try:
            plan = cast_gh.cached(("plan", plan_id), [settings], lambda: client.get_plan(plan_id))
            robot = plan["robot"]
            meshes = cast_gh.cached(("meshes", robot), [settings],
                                    lambda: client.robot_meshes(robot))
            duration = plan["duration_s"]
            fraction = min(max(float(t or 0.0), 0.0), 1.0)
            (pose,) = client.poses(plan_id, [fraction * duration], links=sorted(meshes))
            times = [duration * k / (PATH_SAMPLES - 1) for k in range(PATH_SAMPLES)]
            path_poses = cast_gh.cached(("path", plan_id), [settings],
                                        lambda: client.poses(plan_id, times, links=[]))
            cables = client.cable(robot, pose["joint_values"])
        except Exception as error:
            cast_gh.fail(ghenv, error)  # noqa: F821
            return None, None, None, None, None
        posed = []
        for name in sorted(meshes):
            X = cast_gh.transformation_from_json(pose["links"][name]["matrix"])
            posed.append(cast_gh.rhino_mesh(meshes[name].transformed(X)))
        paths = []
        for tool in sorted(path_poses[0]["tools"]):
            points = [p["tools"][tool]["frame"]["point"] for p in path_poses]
            paths.append(cast_gh.rhino_polyline(points))
        hoses = [cast_gh.rhino_polyline(branch["points"])
                 for cable in cables if cable["model"] == "curve"
                 for branch in cable.get("branches", [])]
        mesh = plan.get("mesh_clearance_m") or {}
        cable_m = mesh.get("cable")
        clearance = "closest along the plan (meshes): obstacle %.3f m, self %.3f m, cable %s" % (
            mesh.get("obstacle", float("nan")), mesh.get("self", float("nan")),
            "-" if cable_m is None else "%.3f m" % cable_m)
        return posed, paths, hoses, clearance, pose["t"]
