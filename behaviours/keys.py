"""Blackboard keys: one place for every key, its type and who writes it.

Keys are absolute (py_trees 2.x namespaces). Every behaviour registers the keys it uses with
explicit READ or WRITE access.
"""

# ---- robot state (written by Sense, Localize)
POSE = "/robot/pose"  #: tuple (x, y, yaw) map frame, or None before the first estimate. [w] Sense
POSE_SPREAD = "/robot/pose_spread"  #: tuple (xy m, yaw rad, mode mass). [w] Sense
LOCALIZED = "/robot/localized"  #: bool, the filter converged after the localization spin. [w] Localize

# ---- what the robot knows of the world (written by Sense, Wander)
FACES = "/world/faces"  #: list of confirmed face TrackedObjects. [w] Sense
RINGS = "/world/rings"  #: list of confirmed ring TrackedObjects. [w] Sense
CYLINDERS = "/world/cylinders"  #: list of confirmed cylinder TrackedObjects. [w] Sense
COINS = "/world/coins"  #: list of confirmed TrackedObjects of coins lying on the floor. [w] Sense
SIGHTINGS = "/world/sightings"  #: list of unconfirmed TrackedObjects seen at least once. [w] Sense
CHECKED = "/world/checked"  #: set of track ids already looked at closely. [w] look-closer job
LOOK_TARGET = "/world/look_target"  #: the sighting being looked at closely, or None. [w] look-closer job
RELOOK_TARGET = "/world/relook_target"  #: the ATTEMPTS key of the set-aside target being looked at again, or None. [w] look-again job
EXPLORED = "/world/explored"  #: bool, every exploration point visited. [w] Wander
EXPLORE_INDEX = "/explore/index"  #: int, next exploration point (Wander resumes here). [w] Wander
EXPLORE_PASS = "/explore/pass"  #: int, 1 for the first tour, 2 for the second (a search for what the first missed). [w] Give up
EXPLORE_TOUR = "/explore/tour"  #: navigation.exploration.Tour, computed at the first visit of each pass (None: to be computed). [w] Wander, Give up

# ---- the story (written by the story's nodes, story/)
GARGAMEL = "/story/gargamel"  #: str name of the person whose gallery role is gargamel, or None before the first tick. [w] Who is who
PREFS = "/story/prefs"  #: tuple (hair_length, hair_colour) Gargamel likes, or None. [w] AskGargamel
WOMAN = "/story/woman"  #: str name of the woman being courted, or None. [w] ChooseWoman
REJECTED = "/story/rejected"  #: dict name -> reason she is out of the story. [w] story steps
FAVOURITE = "/story/favourite"  #: dict name -> favourite colour. [w] AskColour
APPROVED = "/story/approved"  #: str name Gargamel approved, or None. [w] AskApproval
COIN = "/story/coin"  #: str colour of the well the coin went into, or None. [w] TossCoin
TOSS = "/story/toss"  #: (sim time, colour, well (x, y), ids of the coins seen on the floor before) of the last toss, or None. [w] coin job
COINED = "/story/coined"  #: list of the colours of the wells a coin is known to lie in (every toss judged in, not only the last). [w] coin job
TOSSED = "/story/tossed"  #: list of the colours of the wells a coin was released over, in order (a toss judged a miss too). [w] coin job
RING = "/story/ring"  #: str colour of the ring on the hook, or None. [w] PickRing
ANSWER = "/story/answer"  #: str her answer to the proposal, or None. [w] Propose
OUTCOME = "/story/outcome"  #: None, or tuple ("success" | "failure", reason). [w] story, budget
DROPPED = "/story/dropped"  #: list of (x, y) of rings the robot took off the wall or put down (not to be picked again there). [w] story
ATTEMPTS = "/story/attempts"  #: dict "job|target" -> failures, reasons, next try, rounds, set aside (story.people.Attempts). [w] Attempts, Give up
RING_HOME = "/story/ring_home"  #: (colour, (x, y, z), approach pose or None) of the ring on the hook: where it hung before it was picked; None. [w] ring job, hang-back job
RELEASING = "/story/releasing"  #: bool, the arm is putting a ring down on purpose (DropRing, HangRing). [w] DropRing, HangRing
HEARD_FROM = "/story/heard_from"  #: dict name -> tuple of behaviours.greet.HeardAt (the robot's estimated pose and the sim time at each reply of that person, understood or not, oldest first): where she can hear it. [w] Ask (with ``who``)
EVENTS = "/story/events"  #: list of (sim time, text): what the robot did and decided. [w] all
DEADLINE = "/mission/deadline"  #: float, the simulated time (s) at which the mission's time budget runs out, or None (no budget). [w] Time budget
RECOVERIES = "/story/recoveries"  #: tuple of (sim time, kind, trigger), see behaviours/recovery.py. [w] recovering behaviours

ALL = (POSE, POSE_SPREAD, LOCALIZED, FACES, RINGS, CYLINDERS, COINS, SIGHTINGS, CHECKED, LOOK_TARGET, RELOOK_TARGET, EXPLORED, EXPLORE_INDEX, EXPLORE_PASS, EXPLORE_TOUR, GARGAMEL, PREFS, WOMAN,
       REJECTED, FAVOURITE, APPROVED, COIN, COINED, TOSS, TOSSED, RING, ANSWER, OUTCOME, DROPPED, ATTEMPTS, RING_HOME, RELEASING, HEARD_FROM, EVENTS, RECOVERIES, DEADLINE)


#: The keys the story's generic nodes (behaviours/nodes.py) and jobs read and write.
STORY_KEYS = (POSE, FACES, RINGS, CYLINDERS, EXPLORED, PREFS, WOMAN,
              REJECTED, FAVOURITE, APPROVED, COIN, RING, ANSWER, OUTCOME,
              EVENTS, LOCALIZED, SIGHTINGS, CHECKED, LOOK_TARGET, RELOOK_TARGET, DROPPED, ATTEMPTS,
              EXPLORE_INDEX, RECOVERIES, GARGAMEL, COINS, TOSS, EXPLORE_PASS,
              RING_HOME, EXPLORE_TOUR, TOSSED, COINED)


def defaults() -> dict:
    """Initial values of every key (a fresh mission)."""
    return {POSE: None, POSE_SPREAD: (float("inf"), float("inf"), 0.0), LOCALIZED: False, FACES: [], RINGS: [],
            CYLINDERS: [], COINS: [], SIGHTINGS: [], CHECKED: set(), LOOK_TARGET: None, RELOOK_TARGET: None, EXPLORED: False, EXPLORE_INDEX: 0, EXPLORE_PASS: 1, EXPLORE_TOUR: None, GARGAMEL: None, PREFS: None, WOMAN: None, REJECTED: {},
            FAVOURITE: {}, APPROVED: None, COIN: None, COINED: [], TOSS: None, TOSSED: [], RING: None, ANSWER: None, OUTCOME: None, DROPPED: [], ATTEMPTS: {}, RING_HOME: None, RELEASING: False,
            HEARD_FROM: {}, EVENTS: [], RECOVERIES: (), DEADLINE: None}
