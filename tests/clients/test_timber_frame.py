#!/usr/bin/env python3
"""compas_timber's test model (examples/timber_frame/model.json) through the Python client:
assembly_from_timber_model() takes the file, its JSON or an object with __data__, answers the
assembly the CLI writes (examples/timber_frame/assembly.json), and a beam that cannot be built
is a CastError naming it.

Usage: test_timber_frame.py [CAST_SERVER] [unittest options] (or $CAST_SERVER)
"""

import copy
import json
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
sys.path.insert(0, HERE)

from cast_client import CastClient, CastError  # noqa: E402
from server_process import ServerProcess, server_binary  # noqa: E402

SERVER_BINARY = server_binary(__name__ == "__main__")
EXAMPLE = os.path.join(REPO, "examples", "timber_frame")
SERVER = None


def setUpModule():
    global SERVER
    SERVER = ServerProcess(SERVER_BINARY).start()


def tearDownModule():
    if SERVER is not None:
        SERVER.stop()


class Model(object):
    """A stand-in for a compas_timber TimberModel: what the client reads of one (compas 2.x's
    __dtype__ and __data__)."""

    __dtype__ = "compas_timber.model/TimberModel"

    def __init__(self, data):
        self.__data__ = data


class TimberFrameTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=300)
        with open(os.path.join(EXAMPLE, "model.json")) as f:
            cls.model = json.load(f)
        with open(os.path.join(EXAMPLE, "assembly.json")) as f:
            cls.committed = json.load(f)

    def test_the_model_in_every_shape_gives_the_committed_assembly(self):
        for model in (os.path.join(EXAMPLE, "model.json"), self.model, Model(self.model["data"])):
            built = self.client.assembly_from_timber_model(model)
            self.assertEqual(built["assembly"], self.committed)
            self.assertEqual(len(built["beams"]), 31)
            self.assertEqual(sorted(built["beams"]), sorted(self.model["data"]["elements"]))
            self.assertGreaterEqual(built["maneuvers"], 300)
            self.assertEqual(built["nails"] + len(built["warnings"]), 63)

    def test_a_placed_and_turned_model_moves_with_its_origin(self):
        built = self.client.assembly_from_timber_model(
            self.model, cell={"origin": [6.0, 2.5, 0.66], "yaw_deg": 90})
        beams = dict((o["id"], o) for o in built["assembly"]["objects"])
        self.assertIn("table", beams)
        self.assertIn("rack", beams)
        self.assertNotEqual(built["assembly"], self.committed)

    def test_a_beam_that_cannot_be_built_is_an_error_naming_it(self):
        model = copy.deepcopy(self.model)
        guid = sorted(model["data"]["elements"])[0]
        model["data"]["elements"][guid]["data"]["frame"]["data"]["point"][2] = 9000.0
        with self.assertRaises(CastError) as caught:
            self.client.assembly_from_timber_model(model)
        e = caught.exception
        self.assertEqual((e.status, e.path), (400, "/model/data/elements/" + guid))
        self.assertIn(guid, e.message)
        with self.assertRaises(CastError) as caught:
            self.client.assembly_from_timber_model(self.model, units="inch")
        self.assertEqual(caught.exception.path, "/units")


if __name__ == "__main__":
    if not SERVER_BINARY:
        print("test_timber_frame: no cast-server binary (give it or set CAST_SERVER)")
        sys.exit(77)
    unittest.main()
