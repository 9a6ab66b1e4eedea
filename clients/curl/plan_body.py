#!/usr/bin/env python3
"""plan_body.py SCENE_ID [PLAN_JSON] [--async]: prints a POST /v1/plans body.

Takes examples/post_and_lintel/plan.json (start, goal, options; its scene is inline) and plans
it in the stored scene SCENE_ID instead.
"""
import json
import os
import sys

args = [a for a in sys.argv[1:] if a != "--async"]
if not args:
    sys.exit("usage: plan_body.py SCENE_ID [PLAN_JSON] [--async]")
default = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                       "..", "..", "examples", "post_and_lintel", "plan.json")
with open(args[1] if len(args) > 1 else default) as f:
    body = json.load(f)
body["scene"] = args[0]
if "--async" in sys.argv:
    body["async"] = True
json.dump(body, sys.stdout)
