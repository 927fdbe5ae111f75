"""The 78-case validation list: every validation object of the training split (the objects that
training holds out by the hash in model.data.splits), each once, seeded by the list's name. A
larger list than the 40 of bench/results/validation_dc, for comparing training rounds without
touching the test split. python bench/results/validation_all/make_cases.py > cases.json"""

import json

from model.benchmark_cases import case_seed
from model.data.splits import is_validation_object
from model.objects import object_ids

NAME = "validation-all-v1"
ids = [i for i in object_ids("train") if is_validation_object(i, 0.1)]
print(
    json.dumps(
        {
            "name": NAME,
            "rule": "every validation object of the training split (val_fraction 0.1), in split order; "
            "seed = sha256(name:object_id)",
            "cases": [{"object_id": i, "seed": case_seed(NAME, i)} for i in ids],
        },
        indent=1,
    )
)
