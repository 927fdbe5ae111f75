from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Points(_message.Message):
    __slots__ = ("xyz",)
    XYZ_FIELD_NUMBER: _ClassVar[int]
    xyz: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, xyz: _Optional[_Iterable[float]] = ...) -> None: ...

class MeshFile(_message.Message):
    __slots__ = ("data", "format")
    DATA_FIELD_NUMBER: _ClassVar[int]
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    data: bytes
    format: str
    def __init__(self, data: _Optional[bytes] = ..., format: _Optional[str] = ...) -> None: ...

class Cloud(_message.Message):
    __slots__ = ("points", "f32le", "file", "depth", "units")
    POINTS_FIELD_NUMBER: _ClassVar[int]
    F32LE_FIELD_NUMBER: _ClassVar[int]
    FILE_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    UNITS_FIELD_NUMBER: _ClassVar[int]
    points: Points
    f32le: bytes
    file: MeshFile
    depth: DepthImage
    units: str
    def __init__(self, points: _Optional[_Union[Points, _Mapping]] = ..., f32le: _Optional[bytes] = ..., file: _Optional[_Union[MeshFile, _Mapping]] = ..., depth: _Optional[_Union[DepthImage, _Mapping]] = ..., units: _Optional[str] = ...) -> None: ...

class DepthImage(_message.Message):
    __slots__ = ("data", "format", "intrinsics", "mask", "mask_format", "depth_units")
    DATA_FIELD_NUMBER: _ClassVar[int]
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    INTRINSICS_FIELD_NUMBER: _ClassVar[int]
    MASK_FIELD_NUMBER: _ClassVar[int]
    MASK_FORMAT_FIELD_NUMBER: _ClassVar[int]
    DEPTH_UNITS_FIELD_NUMBER: _ClassVar[int]
    data: bytes
    format: str
    intrinsics: Intrinsics
    mask: bytes
    mask_format: str
    depth_units: str
    def __init__(self, data: _Optional[bytes] = ..., format: _Optional[str] = ..., intrinsics: _Optional[_Union[Intrinsics, _Mapping]] = ..., mask: _Optional[bytes] = ..., mask_format: _Optional[str] = ..., depth_units: _Optional[str] = ...) -> None: ...

class Intrinsics(_message.Message):
    __slots__ = ("fx", "fy", "cx", "cy")
    FX_FIELD_NUMBER: _ClassVar[int]
    FY_FIELD_NUMBER: _ClassVar[int]
    CX_FIELD_NUMBER: _ClassVar[int]
    CY_FIELD_NUMBER: _ClassVar[int]
    fx: float
    fy: float
    cx: float
    cy: float
    def __init__(self, fx: _Optional[float] = ..., fy: _Optional[float] = ..., cx: _Optional[float] = ..., cy: _Optional[float] = ...) -> None: ...

class SupportPlane(_message.Message):
    __slots__ = ("normal", "point")
    NORMAL_FIELD_NUMBER: _ClassVar[int]
    POINT_FIELD_NUMBER: _ClassVar[int]
    normal: _containers.RepeatedScalarFieldContainer[float]
    point: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, normal: _Optional[_Iterable[float]] = ..., point: _Optional[_Iterable[float]] = ...) -> None: ...

class Region(_message.Message):
    __slots__ = ("mask", "box", "sphere")
    class Box(_message.Message):
        __slots__ = ("min", "max")
        MIN_FIELD_NUMBER: _ClassVar[int]
        MAX_FIELD_NUMBER: _ClassVar[int]
        min: _containers.RepeatedScalarFieldContainer[float]
        max: _containers.RepeatedScalarFieldContainer[float]
        def __init__(self, min: _Optional[_Iterable[float]] = ..., max: _Optional[_Iterable[float]] = ...) -> None: ...
    class Sphere(_message.Message):
        __slots__ = ("center", "radius")
        CENTER_FIELD_NUMBER: _ClassVar[int]
        RADIUS_FIELD_NUMBER: _ClassVar[int]
        center: _containers.RepeatedScalarFieldContainer[float]
        radius: float
        def __init__(self, center: _Optional[_Iterable[float]] = ..., radius: _Optional[float] = ...) -> None: ...
    class Mask(_message.Message):
        __slots__ = ("inside",)
        INSIDE_FIELD_NUMBER: _ClassVar[int]
        inside: _containers.RepeatedScalarFieldContainer[bool]
        def __init__(self, inside: _Optional[_Iterable[bool]] = ...) -> None: ...
    MASK_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    SPHERE_FIELD_NUMBER: _ClassVar[int]
    mask: Region.Mask
    box: Region.Box
    sphere: Region.Sphere
    def __init__(self, mask: _Optional[_Union[Region.Mask, _Mapping]] = ..., box: _Optional[_Union[Region.Box, _Mapping]] = ..., sphere: _Optional[_Union[Region.Sphere, _Mapping]] = ...) -> None: ...

class ContactMapsRequest(_message.Message):
    __slots__ = ("cloud", "n_samples", "seed", "camera", "remove_outliers", "contact_region", "avoid_region", "hand")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    N_SAMPLES_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    CAMERA_FIELD_NUMBER: _ClassVar[int]
    REMOVE_OUTLIERS_FIELD_NUMBER: _ClassVar[int]
    CONTACT_REGION_FIELD_NUMBER: _ClassVar[int]
    AVOID_REGION_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    cloud: Cloud
    n_samples: int
    seed: int
    camera: _containers.RepeatedScalarFieldContainer[float]
    remove_outliers: bool
    contact_region: Region
    avoid_region: Region
    hand: str
    def __init__(self, cloud: _Optional[_Union[Cloud, _Mapping]] = ..., n_samples: _Optional[int] = ..., seed: _Optional[int] = ..., camera: _Optional[_Iterable[float]] = ..., remove_outliers: _Optional[bool] = ..., contact_region: _Optional[_Union[Region, _Mapping]] = ..., avoid_region: _Optional[_Union[Region, _Mapping]] = ..., hand: _Optional[str] = ...) -> None: ...

class LabelMap(_message.Message):
    __slots__ = ("labels",)
    LABELS_FIELD_NUMBER: _ClassVar[int]
    labels: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, labels: _Optional[_Iterable[int]] = ...) -> None: ...

class HandModel(_message.Message):
    __slots__ = ("name", "hash", "side")
    NAME_FIELD_NUMBER: _ClassVar[int]
    HASH_FIELD_NUMBER: _ClassVar[int]
    SIDE_FIELD_NUMBER: _ClassVar[int]
    name: str
    hash: str
    side: str
    def __init__(self, name: _Optional[str] = ..., hash: _Optional[str] = ..., side: _Optional[str] = ...) -> None: ...

class ContactMapsResponse(_message.Message):
    __slots__ = ("maps", "fingers", "source", "seed", "notes", "hand_model")
    MAPS_FIELD_NUMBER: _ClassVar[int]
    FINGERS_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    NOTES_FIELD_NUMBER: _ClassVar[int]
    HAND_MODEL_FIELD_NUMBER: _ClassVar[int]
    maps: _containers.RepeatedCompositeFieldContainer[LabelMap]
    fingers: _containers.RepeatedScalarFieldContainer[str]
    source: str
    seed: int
    notes: _containers.RepeatedScalarFieldContainer[str]
    hand_model: HandModel
    def __init__(self, maps: _Optional[_Iterable[_Union[LabelMap, _Mapping]]] = ..., fingers: _Optional[_Iterable[str]] = ..., source: _Optional[str] = ..., seed: _Optional[int] = ..., notes: _Optional[_Iterable[str]] = ..., hand_model: _Optional[_Union[HandModel, _Mapping]] = ...) -> None: ...

class FingerWeights(_message.Message):
    __slots__ = ("thumb", "index", "middle", "ring", "pinky")
    THUMB_FIELD_NUMBER: _ClassVar[int]
    INDEX_FIELD_NUMBER: _ClassVar[int]
    MIDDLE_FIELD_NUMBER: _ClassVar[int]
    RING_FIELD_NUMBER: _ClassVar[int]
    PINKY_FIELD_NUMBER: _ClassVar[int]
    thumb: float
    index: float
    middle: float
    ring: float
    pinky: float
    def __init__(self, thumb: _Optional[float] = ..., index: _Optional[float] = ..., middle: _Optional[float] = ..., ring: _Optional[float] = ..., pinky: _Optional[float] = ...) -> None: ...

class ReturnFields(_message.Message):
    __slots__ = ("vertices", "faces", "joints", "trajectory")
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    FACES_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    vertices: bool
    faces: bool
    joints: bool
    trajectory: bool
    def __init__(self, vertices: _Optional[bool] = ..., faces: _Optional[bool] = ..., joints: _Optional[bool] = ..., trajectory: _Optional[bool] = ...) -> None: ...

class GraspRequest(_message.Message):
    __slots__ = ("cloud", "contact_map", "n_samples", "finger_weights", "directions", "iterations", "seed", "returns", "wait_s", "camera", "support_plane", "remove_outliers", "contact_region", "avoid_region", "hand", "n_grasps", "evaluate")
    CLOUD_FIELD_NUMBER: _ClassVar[int]
    CONTACT_MAP_FIELD_NUMBER: _ClassVar[int]
    N_SAMPLES_FIELD_NUMBER: _ClassVar[int]
    FINGER_WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    DIRECTIONS_FIELD_NUMBER: _ClassVar[int]
    ITERATIONS_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    RETURNS_FIELD_NUMBER: _ClassVar[int]
    WAIT_S_FIELD_NUMBER: _ClassVar[int]
    CAMERA_FIELD_NUMBER: _ClassVar[int]
    SUPPORT_PLANE_FIELD_NUMBER: _ClassVar[int]
    REMOVE_OUTLIERS_FIELD_NUMBER: _ClassVar[int]
    CONTACT_REGION_FIELD_NUMBER: _ClassVar[int]
    AVOID_REGION_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    N_GRASPS_FIELD_NUMBER: _ClassVar[int]
    EVALUATE_FIELD_NUMBER: _ClassVar[int]
    cloud: Cloud
    contact_map: _containers.RepeatedScalarFieldContainer[int]
    n_samples: int
    finger_weights: FingerWeights
    directions: int
    iterations: int
    seed: int
    returns: ReturnFields
    wait_s: float
    camera: _containers.RepeatedScalarFieldContainer[float]
    support_plane: SupportPlane
    remove_outliers: bool
    contact_region: Region
    avoid_region: Region
    hand: str
    n_grasps: int
    evaluate: bool
    def __init__(self, cloud: _Optional[_Union[Cloud, _Mapping]] = ..., contact_map: _Optional[_Iterable[int]] = ..., n_samples: _Optional[int] = ..., finger_weights: _Optional[_Union[FingerWeights, _Mapping]] = ..., directions: _Optional[int] = ..., iterations: _Optional[int] = ..., seed: _Optional[int] = ..., returns: _Optional[_Union[ReturnFields, _Mapping]] = ..., wait_s: _Optional[float] = ..., camera: _Optional[_Iterable[float]] = ..., support_plane: _Optional[_Union[SupportPlane, _Mapping]] = ..., remove_outliers: _Optional[bool] = ..., contact_region: _Optional[_Union[Region, _Mapping]] = ..., avoid_region: _Optional[_Union[Region, _Mapping]] = ..., hand: _Optional[str] = ..., n_grasps: _Optional[int] = ..., evaluate: _Optional[bool] = ...) -> None: ...

class JobRef(_message.Message):
    __slots__ = ("id",)
    ID_FIELD_NUMBER: _ClassVar[int]
    id: str
    def __init__(self, id: _Optional[str] = ...) -> None: ...

class Job(_message.Message):
    __slots__ = ("id", "kind", "state", "created_at", "started_at", "finished_at", "attempts", "progress", "cancel_requested", "error", "result")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[Job.State]
        STATE_QUEUED: _ClassVar[Job.State]
        STATE_RUNNING: _ClassVar[Job.State]
        STATE_SUCCEEDED: _ClassVar[Job.State]
        STATE_FAILED: _ClassVar[Job.State]
        STATE_CANCELLED: _ClassVar[Job.State]
    STATE_UNSPECIFIED: Job.State
    STATE_QUEUED: Job.State
    STATE_RUNNING: Job.State
    STATE_SUCCEEDED: Job.State
    STATE_FAILED: Job.State
    STATE_CANCELLED: Job.State
    ID_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    CREATED_AT_FIELD_NUMBER: _ClassVar[int]
    STARTED_AT_FIELD_NUMBER: _ClassVar[int]
    FINISHED_AT_FIELD_NUMBER: _ClassVar[int]
    ATTEMPTS_FIELD_NUMBER: _ClassVar[int]
    PROGRESS_FIELD_NUMBER: _ClassVar[int]
    CANCEL_REQUESTED_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    RESULT_FIELD_NUMBER: _ClassVar[int]
    id: str
    kind: str
    state: Job.State
    created_at: float
    started_at: float
    finished_at: float
    attempts: int
    progress: Progress
    cancel_requested: bool
    error: JobError
    result: GraspResult
    def __init__(self, id: _Optional[str] = ..., kind: _Optional[str] = ..., state: _Optional[_Union[Job.State, str]] = ..., created_at: _Optional[float] = ..., started_at: _Optional[float] = ..., finished_at: _Optional[float] = ..., attempts: _Optional[int] = ..., progress: _Optional[_Union[Progress, _Mapping]] = ..., cancel_requested: _Optional[bool] = ..., error: _Optional[_Union[JobError, _Mapping]] = ..., result: _Optional[_Union[GraspResult, _Mapping]] = ...) -> None: ...

class Progress(_message.Message):
    __slots__ = ("done", "total", "fraction")
    DONE_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    FRACTION_FIELD_NUMBER: _ClassVar[int]
    done: int
    total: int
    fraction: float
    def __init__(self, done: _Optional[int] = ..., total: _Optional[int] = ..., fraction: _Optional[float] = ...) -> None: ...

class JobError(_message.Message):
    __slots__ = ("type", "detail", "field")
    TYPE_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    FIELD_FIELD_NUMBER: _ClassVar[int]
    type: str
    detail: str
    field: str
    def __init__(self, type: _Optional[str] = ..., detail: _Optional[str] = ..., field: _Optional[str] = ...) -> None: ...

class Mano(_message.Message):
    __slots__ = ("global_orient", "hand_pose", "betas", "transl")
    GLOBAL_ORIENT_FIELD_NUMBER: _ClassVar[int]
    HAND_POSE_FIELD_NUMBER: _ClassVar[int]
    BETAS_FIELD_NUMBER: _ClassVar[int]
    TRANSL_FIELD_NUMBER: _ClassVar[int]
    global_orient: _containers.RepeatedScalarFieldContainer[float]
    hand_pose: _containers.RepeatedScalarFieldContainer[float]
    betas: _containers.RepeatedScalarFieldContainer[float]
    transl: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, global_orient: _Optional[_Iterable[float]] = ..., hand_pose: _Optional[_Iterable[float]] = ..., betas: _Optional[_Iterable[float]] = ..., transl: _Optional[_Iterable[float]] = ...) -> None: ...

class Energies(_message.Message):
    __slots__ = ("dis", "dct", "dcf", "net", "pen", "limit", "scene")
    DIS_FIELD_NUMBER: _ClassVar[int]
    DCT_FIELD_NUMBER: _ClassVar[int]
    DCF_FIELD_NUMBER: _ClassVar[int]
    NET_FIELD_NUMBER: _ClassVar[int]
    PEN_FIELD_NUMBER: _ClassVar[int]
    LIMIT_FIELD_NUMBER: _ClassVar[int]
    SCENE_FIELD_NUMBER: _ClassVar[int]
    dis: float
    dct: float
    dcf: float
    net: float
    pen: float
    limit: float
    scene: float
    def __init__(self, dis: _Optional[float] = ..., dct: _Optional[float] = ..., dcf: _Optional[float] = ..., net: _Optional[float] = ..., pen: _Optional[float] = ..., limit: _Optional[float] = ..., scene: _Optional[float] = ...) -> None: ...

class PerFinger(_message.Message):
    __slots__ = ("thumb", "index", "middle", "ring", "pinky")
    THUMB_FIELD_NUMBER: _ClassVar[int]
    INDEX_FIELD_NUMBER: _ClassVar[int]
    MIDDLE_FIELD_NUMBER: _ClassVar[int]
    RING_FIELD_NUMBER: _ClassVar[int]
    PINKY_FIELD_NUMBER: _ClassVar[int]
    thumb: float
    index: float
    middle: float
    ring: float
    pinky: float
    def __init__(self, thumb: _Optional[float] = ..., index: _Optional[float] = ..., middle: _Optional[float] = ..., ring: _Optional[float] = ..., pinky: _Optional[float] = ...) -> None: ...

class Candidate(_message.Message):
    __slots__ = ("rank", "sample", "direction", "mano", "energies", "classifier_probability", "penetrating_points", "tip_distance_mm", "hold_probability", "plane_clearance", "avoid_clearance")
    RANK_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_FIELD_NUMBER: _ClassVar[int]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    MANO_FIELD_NUMBER: _ClassVar[int]
    ENERGIES_FIELD_NUMBER: _ClassVar[int]
    CLASSIFIER_PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    PENETRATING_POINTS_FIELD_NUMBER: _ClassVar[int]
    TIP_DISTANCE_MM_FIELD_NUMBER: _ClassVar[int]
    HOLD_PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    PLANE_CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    AVOID_CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    rank: int
    sample: int
    direction: int
    mano: Mano
    energies: Energies
    classifier_probability: float
    penetrating_points: int
    tip_distance_mm: PerFinger
    hold_probability: float
    plane_clearance: float
    avoid_clearance: float
    def __init__(self, rank: _Optional[int] = ..., sample: _Optional[int] = ..., direction: _Optional[int] = ..., mano: _Optional[_Union[Mano, _Mapping]] = ..., energies: _Optional[_Union[Energies, _Mapping]] = ..., classifier_probability: _Optional[float] = ..., penetrating_points: _Optional[int] = ..., tip_distance_mm: _Optional[_Union[PerFinger, _Mapping]] = ..., hold_probability: _Optional[float] = ..., plane_clearance: _Optional[float] = ..., avoid_clearance: _Optional[float] = ...) -> None: ...

class Evaluation(_message.Message):
    __slots__ = ("success", "volume_cm3", "depth_cm", "displacement_cm", "strict_success", "hold_directions", "hold_displacements_cm", "epsilon", "force_closure")
    class HoldDisplacementsCmEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    SUCCESS_FIELD_NUMBER: _ClassVar[int]
    VOLUME_CM3_FIELD_NUMBER: _ClassVar[int]
    DEPTH_CM_FIELD_NUMBER: _ClassVar[int]
    DISPLACEMENT_CM_FIELD_NUMBER: _ClassVar[int]
    STRICT_SUCCESS_FIELD_NUMBER: _ClassVar[int]
    HOLD_DIRECTIONS_FIELD_NUMBER: _ClassVar[int]
    HOLD_DISPLACEMENTS_CM_FIELD_NUMBER: _ClassVar[int]
    EPSILON_FIELD_NUMBER: _ClassVar[int]
    FORCE_CLOSURE_FIELD_NUMBER: _ClassVar[int]
    success: bool
    volume_cm3: float
    depth_cm: float
    displacement_cm: float
    strict_success: bool
    hold_directions: int
    hold_displacements_cm: _containers.ScalarMap[str, float]
    epsilon: float
    force_closure: bool
    def __init__(self, success: _Optional[bool] = ..., volume_cm3: _Optional[float] = ..., depth_cm: _Optional[float] = ..., displacement_cm: _Optional[float] = ..., strict_success: _Optional[bool] = ..., hold_directions: _Optional[int] = ..., hold_displacements_cm: _Optional[_Mapping[str, float]] = ..., epsilon: _Optional[float] = ..., force_closure: _Optional[bool] = ...) -> None: ...

class DistinctGrasp(_message.Message):
    __slots__ = ("candidate", "grasp", "vertices", "evaluation")
    CANDIDATE_FIELD_NUMBER: _ClassVar[int]
    GRASP_FIELD_NUMBER: _ClassVar[int]
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    EVALUATION_FIELD_NUMBER: _ClassVar[int]
    candidate: int
    grasp: Candidate
    vertices: _containers.RepeatedScalarFieldContainer[float]
    evaluation: Evaluation
    def __init__(self, candidate: _Optional[int] = ..., grasp: _Optional[_Union[Candidate, _Mapping]] = ..., vertices: _Optional[_Iterable[float]] = ..., evaluation: _Optional[_Union[Evaluation, _Mapping]] = ...) -> None: ...

class Diversity(_message.Message):
    __slots__ = ("tip_spread", "cluster_entropy", "cluster_size")
    TIP_SPREAD_FIELD_NUMBER: _ClassVar[int]
    CLUSTER_ENTROPY_FIELD_NUMBER: _ClassVar[int]
    CLUSTER_SIZE_FIELD_NUMBER: _ClassVar[int]
    tip_spread: float
    cluster_entropy: float
    cluster_size: float
    def __init__(self, tip_spread: _Optional[float] = ..., cluster_entropy: _Optional[float] = ..., cluster_size: _Optional[float] = ...) -> None: ...

class Chosen(_message.Message):
    __slots__ = ("sample", "direction")
    SAMPLE_FIELD_NUMBER: _ClassVar[int]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    sample: int
    direction: int
    def __init__(self, sample: _Optional[int] = ..., direction: _Optional[int] = ...) -> None: ...

class ContactMapUsed(_message.Message):
    __slots__ = ("labels", "source", "sample")
    LABELS_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_FIELD_NUMBER: _ClassVar[int]
    labels: _containers.RepeatedScalarFieldContainer[int]
    source: str
    sample: int
    def __init__(self, labels: _Optional[_Iterable[int]] = ..., source: _Optional[str] = ..., sample: _Optional[int] = ...) -> None: ...

class Trajectory(_message.Message):
    __slots__ = ("steps", "vertices", "xyz")
    STEPS_FIELD_NUMBER: _ClassVar[int]
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    XYZ_FIELD_NUMBER: _ClassVar[int]
    steps: int
    vertices: int
    xyz: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, steps: _Optional[int] = ..., vertices: _Optional[int] = ..., xyz: _Optional[_Iterable[float]] = ...) -> None: ...

class GraspResult(_message.Message):
    __slots__ = ("hand_model", "units", "mano_units", "mano", "chosen", "candidates", "contact_map", "contact_maps", "finger_weights", "timings", "notes", "vertices", "faces", "joints", "trajectory", "plane_clearance", "avoid_clearance", "grasps", "diversity", "evaluation")
    class TimingsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    HAND_MODEL_FIELD_NUMBER: _ClassVar[int]
    UNITS_FIELD_NUMBER: _ClassVar[int]
    MANO_UNITS_FIELD_NUMBER: _ClassVar[int]
    MANO_FIELD_NUMBER: _ClassVar[int]
    CHOSEN_FIELD_NUMBER: _ClassVar[int]
    CANDIDATES_FIELD_NUMBER: _ClassVar[int]
    CONTACT_MAP_FIELD_NUMBER: _ClassVar[int]
    CONTACT_MAPS_FIELD_NUMBER: _ClassVar[int]
    FINGER_WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    NOTES_FIELD_NUMBER: _ClassVar[int]
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    FACES_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    PLANE_CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    AVOID_CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    DIVERSITY_FIELD_NUMBER: _ClassVar[int]
    EVALUATION_FIELD_NUMBER: _ClassVar[int]
    hand_model: HandModel
    units: str
    mano_units: str
    mano: Mano
    chosen: Chosen
    candidates: _containers.RepeatedCompositeFieldContainer[Candidate]
    contact_map: ContactMapUsed
    contact_maps: _containers.RepeatedCompositeFieldContainer[LabelMap]
    finger_weights: PerFinger
    timings: _containers.ScalarMap[str, float]
    notes: _containers.RepeatedScalarFieldContainer[str]
    vertices: _containers.RepeatedScalarFieldContainer[float]
    faces: _containers.RepeatedScalarFieldContainer[int]
    joints: _containers.RepeatedScalarFieldContainer[float]
    trajectory: Trajectory
    plane_clearance: float
    avoid_clearance: float
    grasps: _containers.RepeatedCompositeFieldContainer[DistinctGrasp]
    diversity: Diversity
    evaluation: Evaluation
    def __init__(self, hand_model: _Optional[_Union[HandModel, _Mapping]] = ..., units: _Optional[str] = ..., mano_units: _Optional[str] = ..., mano: _Optional[_Union[Mano, _Mapping]] = ..., chosen: _Optional[_Union[Chosen, _Mapping]] = ..., candidates: _Optional[_Iterable[_Union[Candidate, _Mapping]]] = ..., contact_map: _Optional[_Union[ContactMapUsed, _Mapping]] = ..., contact_maps: _Optional[_Iterable[_Union[LabelMap, _Mapping]]] = ..., finger_weights: _Optional[_Union[PerFinger, _Mapping]] = ..., timings: _Optional[_Mapping[str, float]] = ..., notes: _Optional[_Iterable[str]] = ..., vertices: _Optional[_Iterable[float]] = ..., faces: _Optional[_Iterable[int]] = ..., joints: _Optional[_Iterable[float]] = ..., trajectory: _Optional[_Union[Trajectory, _Mapping]] = ..., plane_clearance: _Optional[float] = ..., avoid_clearance: _Optional[float] = ..., grasps: _Optional[_Iterable[_Union[DistinctGrasp, _Mapping]]] = ..., diversity: _Optional[_Union[Diversity, _Mapping]] = ..., evaluation: _Optional[_Union[Evaluation, _Mapping]] = ...) -> None: ...
