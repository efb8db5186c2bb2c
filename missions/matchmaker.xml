<?xml version="1.0" encoding="UTF-8"?>
<!-- Gargamel's matchmaker: find Gargamel, learn his taste, choose a woman, learn her favourite
     colour, have Gargamel approve of her, toss a coin into the well of her colour, fetch the ring
     of her colour, propose. Sensing runs beside the jobs; the jobs are tried in priority order
     every tick (later story stages first), so the robot does the most advanced step it can and
     explores while what it needs is still unknown. Node types: `mission nodes`. -->
<root BTCPP_format="4" main_tree_to_execute="Matchmaker">
  <BehaviorTree ID="Matchmaker" time_budget="900">
    <ReactiveParallel name="Matchmaker">
      <Sense name="Sense"/>
      <ReactiveFallback name="Priorities">
        <MissionOver name="Mission over?"/>
        <WhoIsWho name="Who is who"/>
        <TimeBudget name="Time budget" budget="{time_budget}"/>
        <HookWatch name="Ring still on the hook?"/>
        <ReactiveSequence name="Localize first">
          <NotLocalized name="Not localized?"/>
          <ReactiveFallback name="Localize or give up">
            <Localize name="Localize"/>
            <GiveUpLocalizing name="Give up localizing"/>
          </ReactiveFallback>
        </ReactiveSequence>
        <ReactiveSequence name="Propose">
          <RingInHand name="Ring in hand?"/>
          <ProposeToHer name="Propose"/>
        </ReactiveSequence>
        <ReactiveSequence name="Hang the old ring back">
          <SpareRingWithHome name="Wrong ring on the hook, its peg known?"/>
          <HangTheRingBack name="Hang the ring back"/>
        </ReactiveSequence>
        <ReactiveSequence name="Drop the old ring">
          <WrongRingNoHome name="Wrong ring on the hook?"/>
          <DropTheRing name="Drop the ring"/>
        </ReactiveSequence>
        <ReactiveSequence name="Get the ring">
          <RingDue name="Coin in, ring not held?"/>
          <PickTheRing name="Pick the ring"/>
        </ReactiveSequence>
        <ReactiveSequence name="Toss a coin">
          <CoinDue name="Approved, coin not tossed?"/>
          <TossTheCoin name="Toss the coin"/>
        </ReactiveSequence>
        <ReactiveSequence name="Gargamel approves?">
          <ToBeApproved name="Her colour known, not approved?"/>
          <GargamelsApproval name="Gargamel's approval"/>
        </ReactiveSequence>
        <ReactiveSequence name="She is back">
          <MissingFoundAgain name="Her missing ring or well found?"/>
          <BackInTheStory name="Back in the story"/>
        </ReactiveSequence>
        <ReactiveSequence name="Cannot court her">
          <CannotCourtHer name="Explored, her ring or well missing?"/>
          <NextCandidate name="Next candidate"/>
        </ReactiveSequence>
        <ReactiveSequence name="Learn her colour">
          <ColourUnknown name="Chosen, colour unknown?"/>
          <AskHerColour name="Ask her favourite colour"/>
        </ReactiveSequence>
        <ReactiveSequence name="Choose a woman">
          <TasteKnownNobodyChosen name="Taste known, nobody chosen?"/>
          <ChooseWoman name="Pick the nearest match"/>
        </ReactiveSequence>
        <ReactiveSequence name="Learn his taste">
          <TasteUnknown name="Gargamel seen, taste unknown?"/>
          <TalkToGargamel name="Talk to Gargamel"/>
        </ReactiveSequence>
        <ReactiveSequence name="Check a sighting">
          <OpenSighting name="Unconfirmed sighting?"/>
          <LookCloser name="Look closer"/>
        </ReactiveSequence>
        <ReactiveSequence name="Look again at a set-aside target">
          <SetAsideNotRelooked name="Set aside, not looked at again?"/>
          <LookAgain name="Look again"/>
        </ReactiveSequence>
        <Wander name="Wander"/>
        <GiveUp name="Give up"/>
      </ReactiveFallback>
    </ReactiveParallel>
  </BehaviorTree>
</root>
