"""Plans one motion of the two arms in a scene: start configuration, a goal (TCP frame or joint
values) per robot, options. Plans when compute is true and the inputs changed; keeps the last
plan otherwise. Red with the server's message when planning fails."""
import json

import Grasshopper

import cast_gh


class CastPlanMotion(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, scene_id, start, goal_robot1, goal_robot2, options, compute):
        goal = {}
        for robot, target in (("robot1", goal_robot1), ("robot2", goal_robot2)):
            if target is None:
                continue
            if isinstance(target, (list, tuple)) and all(isinstance(v, (int, float)) for v in target):
                goal[robot] = list(target)
            else:
                goal[robot] = cast_gh.compas_frame(target)
        if isinstance(options, str):
            options = json.loads(options) if options.strip() else None
        start_values = cast_gh.cast_client.configuration(start)
        inputs = [settings, scene_id, start_values, cast_gh.cast_client.to_data(goal), options]

        if not compute:
            plan = cast_gh.last(ghenv.Component.InstanceGuid)  # noqa: F821
            if plan is None:
                cast_gh.remark(ghenv, "set compute to plan")  # noqa: F821
                return None, None, None, None
        else:
            if not scene_id or not goal:
                cast_gh.fail(ghenv, "a scene id and at least one goal are needed")  # noqa: F821
                return None, None, None, None
            try:
                plan = cast_gh.cached(
                    ghenv.Component.InstanceGuid, inputs,  # noqa: F821
                    lambda: cast_gh.client(settings).plan(scene_id, start, goal, options=options))
            except Exception as error:
                cast_gh.fail(ghenv, error)  # noqa: F821
                return None, None, None, None
        clearance = plan.get("mesh_clearance_m", {}).get("obstacle")
        cast_gh.remark(ghenv, "%s: %.2f s, clearance %.3f m"  # noqa: F821
                       % (plan["id"], plan["duration_s"], clearance if clearance is not None else -1))
        return (plan["id"], cast_gh.cast_client.joint_trajectory(plan), plan["duration_s"],
                clearance)
